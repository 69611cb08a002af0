# CI: the shipped demo courses plus the real courses of ../shared/data (so the
# validation and the convergence study run on the real Tokyo course), with the
# studies cut down so the whole run stays within a few minutes.
tracks_dirs: [data/tracks, ../shared/data/courses]
weather:
  calm: {wind_speed_mps: 0, wind_from_deg: 0, rain: false}
  wind-toward-north-10: {wind_speed_mps: 10, wind_from_deg: 180, rain: false}
  rain: {wind_speed_mps: 0, wind_from_deg: 0, rain: true}
studies:
  random_winds: 2000
  missed_targets: {races: 300}
  convergence: {n: [100, 300, 1000]}
