//! Trajectory generation: CPR compressions by current guidelines and the paper's test
//! trajectory (eq 33).
