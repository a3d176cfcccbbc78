"""Local control: the DWA planner, the MPC refinement, PID velocity loops, pure pursuit."""
