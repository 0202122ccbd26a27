"""The simulated vehicle: full Newton–Euler quadrotor (dynamics), its world (ground,
wind, sensors) and the lockstep MAVLink process (``python -m sitl``)."""
