# Batched lockstep: the state of every world, answering one BatchAction or BatchReset.
uint64 session
uint64 request
uint32 worlds
float64[] rows           # worlds rows of 11 (robot x, y, theta, ball x, y, terminal, event, touched, step,
                         # episode, seq), row-major; see fuzzy_irl_ros/nodes/simulator.py
