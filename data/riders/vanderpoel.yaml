name: Mathieu van der Poel
sex: male
mass_kg: 75
bike_mass_kg: 8.5
cda_m2: 0.23
crr: 0.0025
note: >
  Puncheur. Mass 75 kg as in the paper (PCS weight). bike_mass_kg and cda_m2 are
  assumptions: a time-trial bike of 8 to 9 kg and a CdA at the upper end of the
  elite range, for a rider who is not a time-trial specialist. Power points in
  vanderpoel.mmp.csv are published figures from race files, each with its source.
fit:
  fixed:
    a_w: 25
  note: >
    No published effort is longer than T_CPmax = 1800 s, so A is not determined by
    the data; it is fixed at 25 W, the same assumption as for Ganna. CP, W' and
    Pmax are fitted to eight points.
