"""Code every quadtune process needs: configuration files, frames, vehicle parameters.

None of sitl/, fc/ or gcs/ owns this package; each imports it.
"""
