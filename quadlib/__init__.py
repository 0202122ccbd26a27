"""Code every quadtune process needs: configuration files, frames, vehicle parameters.

None of sitl/, fc/ or gcs/ owns this package; each imports it, and first of all: importing it
asks OpenBLAS and numpy for the same kernels and loops on every x86-64 machine before numpy
loads (quadlib.blas).
"""
from quadlib.blas import pin as _pin

_pin()
