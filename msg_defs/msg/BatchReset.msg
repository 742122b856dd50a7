# Batched lockstep: reset some worlds. Answered by exactly one BatchState.
uint64 session
uint64 request
float64[] rows           # M rows of 7: world, robot x, y, theta, ball x, y, seed (-1: the given poses)
