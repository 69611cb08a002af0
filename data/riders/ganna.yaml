name: Filippo Ganna
sex: male
mass_kg: 82
bike_mass_kg: 8.5
cda_m2: 0.21
crr: 0.0025
note: >
  Time-trial specialist. Mass 82 kg as in the paper. bike_mass_kg and cda_m2 are
  assumptions, not measurements: a UCI-legal time-trial bike of 8 to 9 kg, and a
  CdA in the 0.19 to 0.23 m² range usually quoted for elite time-triallists. The
  power points in ganna.mmp.csv are published figures, each with its source; see
  that file for which efforts were left out and why.
fit:
  fixed:
    a_w: 25
  note: >
    Three published maximal efforts (1 s, 4 min, 20 min) cannot fix four Omni-PD
    parameters, and none is longer than T_CPmax = 1800 s, where A acts. A is
    therefore fixed at 25 W (an MMP decline of A ln 2 = 17 W, about 4 % of CP,
    from 30 to 60 min, the order seen in trained cyclists' curves); CP, W' and
    Pmax are fitted with zero residual degrees of freedom, so their standard
    errors are undefined and the fit flags them.
