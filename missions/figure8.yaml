# The paper's task (Baldini et al. 2017, section 5): take off at (x, y, z) = (3, 0, 0),
# fly an 8 over x in [-3, 3] m, y in [-1.5, 1.5] m at 2 m, land back at the start, yaw 0.
# The paper gives no formula; this reconstruction (README "Figure-8") samples
#   x = x_amplitude cos s,  y = y_amplitude sin 2s,  s = 2 pi k / waypoints, k = 1..waypoints
# which starts and ends at (3, 0), and flies it at a constant path speed.
# Local frame: x East, y North, z Up, origin at home.
home:
  latitude_deg: 43.5867        # Ancona, where the paper was written
  longitude_deg: 13.5150
  altitude_amsl_m: 100.0
start_m: [3.0, 0.0]            # takeoff and landing point, x East, y North
takeoff_altitude_m: 2.0
path:
  shape: figure8
  x_amplitude_m: 3.0
  y_amplitude_m: 1.5
  altitude_m: 2.0
  waypoints: 64
  speed_m_s: 1.0               # path speed; 21.6 m of path, about 30 s of mission in all
land: start                    # land back at start_m
