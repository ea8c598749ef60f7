"""Navigation layer and hybrid executive: fly-by-wire, position sequencing, Ho-Cook planner, LQT, looping."""
