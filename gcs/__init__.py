"""The ground-station script: missions, flights and tuning campaigns (PSO, CMA-ES, Optuna) over MAVLink only."""
import quadlib  # noqa: F401  first: the same BLAS kernels on every machine (quadlib.blas)
