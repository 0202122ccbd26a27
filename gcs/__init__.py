"""The ground-station script: missions, flights and tuning campaigns (PSO, CMA-ES, Optuna) over MAVLink only."""
