"""The flight controller: control laws (fc.control, no I/O) and the MAVLink autopilot process."""
import quadlib  # noqa: F401  first: the same BLAS kernels on every machine (quadlib.blas)
