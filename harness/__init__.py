"""The in-process closed loop: the simulator's world and a flight controller's step
function coupled in one process with no sockets, at the real system's rates. Tests and
benchmarks use it; it shares every line of dynamics and control with sitl/ and fc/."""
import quadlib  # noqa: F401  first: the same BLAS kernels on every machine (quadlib.blas)
