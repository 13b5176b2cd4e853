# The kill matrix's run (test_kill_matrix.cpp): 5 sim s of tripod on flat ground, no
# expectations, so only an incomplete run fails. Short, to fit 27 kills into CI.
name: kill_matrix
duration_s: 5
gait: tripod
