"""The flight controller: control laws (fc.control, no I/O) and the MAVLink autopilot process."""
