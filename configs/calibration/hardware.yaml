# Link and timing settings for `hexgait run-robot` (every key optional; these are the
# defaults). Pass another file with --hardware FILE; --port and --baud override it.
port: null                    # e.g. /dev/ttyUSB0, /dev/serial/by-id/..., socket://host:4000
baud: 57600                   # must match the XBees and the firmware (57600 or 115200)
pose_rate_hz: 50              # POSE frames per second while armed (heartbeats when not)
report_period_ms: 20          # the board reports every 20 ms (sent in HELLO)
watchdog_ms: 230              # the board's watchdog (in ARM): frames stop -> the safe stance on the
                              # pins within this long; + the servos' settle_ms (servos.yaml, 120) = 350 ms
                              # to the body at rest (docs/hardware.md section 8)
link_timeout_s: 0.5           # no valid report for this long -> link lost, disarm, stop
handshake_timeout_s: 0.25     # wait this long for HELLO_ACK ...
handshake_tries: 8            # ... this many times (a new HELLO each time)
arm_timeout_s: 0.3            # wait this long for a report that says ARMED ...
arm_tries: 8                  # ... this many times (a new ARM each time)
disarm_timeout_s: 0.1         # wait this long for a report that says SAFE_STANCE ...
disarm_tries: 8               # ... this many times (a new DISARM each time)
data_age_margin_ms: 30        # warn when sensor data is older than 2 report periods + this
max_link_load: 0.6            # refuse rates that need more of the UART than this
calibration_dir: null         # folder with servos.yaml, distance.yaml, board.yaml; null: configs/calibration
