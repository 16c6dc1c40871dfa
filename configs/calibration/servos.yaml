# Servo calibration: one entry per joint, in any order (channels follow hexgait.names.JOINTS).
# The PC turns a joint angle into a pulse width and sends pulses (docs/protocol.md, POSE):
#   pulse_us = neutral_us + direction * us_per_deg * angle_deg
# Angles: lift + up / - down, swing + front / - back (as in the model and the gait tables).
# The PC clamps every angle to [min_deg, max_deg] and limits joint speed to max_speed_deg_s;
# the firmware clamps every pulse to [min_us, max_us] on its own (the generated header,
# `hexgait firmware-header`), so both sides enforce the limits.
#
# The values below are ASSUMPTIONS for a KRS-784 (REFERENCE section 2): neutral 1.5 ms and
# 0.7-2.3 ms over about 180 degrees (8.89 us/deg); the joint limits are the model's
# (models/hexapod.xml: swing +-45, lift -30..45 degrees). The right side's servos are mounted
# mirrored, hence direction -1. Calibrate each servo before arming a real robot: with the leg
# lifted off the ground, find the pulse of its neutral and of two known angles.
period_us: 20000              # servo pulse period (KRS PWM: 8-20 ms)
max_speed_deg_s: 428.0        # joint speed limit: the KRS-784 assumption, 0.14 s per 60 deg
settle_ms: 120                # servo settling: last pulse change -> joint within 2 deg (the simulated
                              # KRS-784 under the robot's weight: 90-110 ms, docs/hardware.md section 8)
servos:
  #         Mega pin   neutral     direction    mapping           pulse limits             joint limits (deg)        safe stance
  L1_swing: {pin: 22, neutral_us: 1500, direction:  1, us_per_deg: 8.89, min_us: 1050, max_us: 1950, min_deg: -45, max_deg: 45, safe_deg: 0}
  L1_lift:  {pin: 23, neutral_us: 1500, direction:  1, us_per_deg: 8.89, min_us: 1050, max_us: 1950, min_deg: -30, max_deg: 45, safe_deg: 0}
  L2_swing: {pin: 24, neutral_us: 1500, direction:  1, us_per_deg: 8.89, min_us: 1050, max_us: 1950, min_deg: -45, max_deg: 45, safe_deg: 0}
  L2_lift:  {pin: 25, neutral_us: 1500, direction:  1, us_per_deg: 8.89, min_us: 1050, max_us: 1950, min_deg: -30, max_deg: 45, safe_deg: 0}
  L3_swing: {pin: 26, neutral_us: 1500, direction:  1, us_per_deg: 8.89, min_us: 1050, max_us: 1950, min_deg: -45, max_deg: 45, safe_deg: 0}
  L3_lift:  {pin: 27, neutral_us: 1500, direction:  1, us_per_deg: 8.89, min_us: 1050, max_us: 1950, min_deg: -30, max_deg: 45, safe_deg: 0}
  R1_swing: {pin: 28, neutral_us: 1500, direction: -1, us_per_deg: 8.89, min_us: 1050, max_us: 1950, min_deg: -45, max_deg: 45, safe_deg: 0}
  R1_lift:  {pin: 29, neutral_us: 1500, direction: -1, us_per_deg: 8.89, min_us: 1050, max_us: 1950, min_deg: -30, max_deg: 45, safe_deg: 0}
  R2_swing: {pin: 30, neutral_us: 1500, direction: -1, us_per_deg: 8.89, min_us: 1050, max_us: 1950, min_deg: -45, max_deg: 45, safe_deg: 0}
  R2_lift:  {pin: 31, neutral_us: 1500, direction: -1, us_per_deg: 8.89, min_us: 1050, max_us: 1950, min_deg: -30, max_deg: 45, safe_deg: 0}
  R3_swing: {pin: 32, neutral_us: 1500, direction: -1, us_per_deg: 8.89, min_us: 1050, max_us: 1950, min_deg: -45, max_deg: 45, safe_deg: 0}
  R3_lift:  {pin: 33, neutral_us: 1500, direction: -1, us_per_deg: 8.89, min_us: 1050, max_us: 1950, min_deg: -30, max_deg: 45, safe_deg: 0}
