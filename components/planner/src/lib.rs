//! Local policy: Fast Marching planner, collision map and action selection.
