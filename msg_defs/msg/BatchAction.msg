# Batched lockstep: one code per world (0..3 the action, 254 hold, 255 random reset).
# Answered by exactly one BatchState with the same session and request.
uint64 session           # from soccer/batch/configure; a request of another session is rejected
uint64 request           # the client's request number (1, 2, ...), echoed in the answer
uint8[] codes            # exactly one per world
