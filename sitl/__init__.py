"""The simulated vehicle: full Newton–Euler quadrotor (dynamics), its world (ground,
wind, sensors) and the lockstep MAVLink process (``python -m sitl``)."""
import quadlib  # noqa: F401  first: the same BLAS kernels on every machine (quadlib.blas)
