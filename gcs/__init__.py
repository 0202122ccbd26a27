"""The ground-station script: missions, flights and PSO campaigns over MAVLink only."""
