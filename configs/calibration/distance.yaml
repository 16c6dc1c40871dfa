# Distance sensor calibration: raw 10-bit ADC value -> distance (cm), Sharp GP2Y0A21YK.
# The board sends the raw ADC value (docs/protocol.md, REPORT.distance_adc); the PC converts
# it with this table, by linear interpolation between rows. Below the first row's ADC value
# (farther than the table reaches) the reading is "nothing in range"; above the last row it
# is the last row's distance. The experiment config's sensors.distance.window_m then applies
# as in simulation: farther than the window -> nothing in range, nearer -> the near limit.
#
# These rows are the datasheet power fit d = 26.93 V^-1.197 cm (REFERENCE section 4) at a
# 5 V reference, the same conversion hexgait.gait.sensors uses, so a rehearsal on the virtual
# robot sees what `hexgait simulate` sees. Units differ: replace them with your sensor's
# own (put a flat target at known distances, note the ADC value the report shows).
vref_v: 5.0                   # ADC reference (Arduino Mega: the 5 V supply)
table:                        # [adc, cm], adc rising, cm falling
  - [  82,  80.46]   # 0.401 V
  - [  87,  74.95]   # 0.425 V
  - [  92,  70.10]   # 0.450 V
  - [  98,  65.00]   # 0.479 V
  - [ 105,  59.84]   # 0.513 V
  - [ 113,  54.81]   # 0.552 V
  - [ 122,  50.01]   # 0.596 V
  - [ 133,  45.10]   # 0.650 V
  - [ 147,  40.00]   # 0.718 V
  - [ 164,  35.09]   # 0.802 V
  - [ 187,  29.99]   # 0.914 V
  - [ 204,  27.02]   # 0.997 V
  - [ 225,  24.03]   # 1.100 V
  - [ 252,  20.99]   # 1.232 V
  - [ 286,  18.04]   # 1.398 V
  - [ 316,  16.01]   # 1.544 V
  - [ 353,  14.02]   # 1.725 V
  - [ 402,  12.00]   # 1.965 V
  - [ 432,  11.01]   # 2.111 V
  - [ 468,  10.00]   # 2.287 V
  - [ 500,   9.24]   # 2.444 V
