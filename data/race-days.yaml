# Race-day conditions of the validation races (read by `ttpace validate`).
#
# One entry per race and rider of ../shared/data/results/race-results.csv that is
# predicted; the real finishing time is read from there, never from here. Every quantity is
# a mapping with its nominal `value`, its spread (`sd`: a normal distribution,
# cut to the physical range; or `low`/`high`: uniform) and either `source:` (where
# the figure was reported) or `assumed:` (why this value and spread when nothing
# was reported). Nothing here is fitted to the race being predicted.
#
# Keys: race (optional, below), rider (card in data/riders), rider_name (as in
# race-results.csv), course (course name, results/courses/NAME.parquet), date,
# start_time, temperature_c,
# sea_level_pressure_hpa, relative_humidity_pct, wind_speed_mps (at 10 m, as weather
# reports give it: the realistic model reduces it to rider height by its
# wind_height_factor, 0.604; the paper's model takes it as it is), wind_from_deg
# (meteorological: where the wind blows from), road (dry or wet).
#
# An entry is named by its race. To predict a second rider of the same race, name
# the entry anything else (letters, digits, _ and -) and give the race with `race:`;
# YAML's merge key shares the day's weather, which is the race's, not the rider's
# (each entry below carries its name as an anchor, &NAME, to merge from):
#
#   flanders2021-men-itt: &flanders2021-men-itt
#     rider: ganna
#     ...
#   flanders2021-men-itt-walscheid:
#     <<: *flanders2021-men-itt
#     race: flanders2021-men-itt
#     rider: walscheid
#     rider_name: Max Walscheid
#     start_time: {value: "...", source: ...}
#
# rider: and rider_name: are merged too unless given: the entry's card must be the card of
# the rider it predicts (its name:, accents and case aside), or the dry run stops.

tokyo2020-men-itt: &tokyo2020-men-itt
  rider: ganna
  rider_name: Filippo Ganna
  course: tokyo2020-men-itt
  date: 2021-07-28
  start_time:
    value: "about 14:00 JST"
    assumed: >
      the men started after the women (first woman 11:30 JST, 25 riders at 90 s,
      UCI report https://uci.org/article/tokyo-2020-van-vleuten-and-roglic-take-revenge-in-the-individual-time-trial/3bTfYCtLDT1w6kUEzksg3N),
      in three waves; Ganna's own start time was not found
  temperature_c:
    value: 25
    sd: 3
    source: >
      "The temperature is forecast at around 25 C for when the time trials are
      on" (Cyclingnews live report of the women's race, same day,
      https://www.cyclingnews.com/races/olympic-games-2021/women-s-individual-time-trial/live-report/);
      a forecast, not a measurement, hence the 3 C spread
  sea_level_pressure_hpa:
    value: 1008
    sd: 6
    assumed: >
      not reported; Tropical Storm Nepartak was passing off the coast (Cyclingnews
      men's live report), so a little below the standard 1013 hPa, with the
      spread of a day's synoptic pressure
  relative_humidity_pct:
    value: 70
    sd: 15
    assumed: not reported; humid Japanese summer afternoon ("very hot" per voxwomen.com/ttresults)
  wind_speed_mps:
    value: 0
    sd: 2
    assumed: >
      not reported (the live reports mention no wind); planned for calm, with a
      half-normal spread (90 % below 3.3 m/s at 10 m, 2.0 m/s at rider height)
  wind_from_deg:
    value: 0
    low: 0
    high: 360
    assumed: not reported; any direction
  road:
    value: dry
    source: >
      "hints of blue sky ... not the horrible weather conditions that were feared
      with Tropical Storm Nepartak" (Cyclingnews men's live report,
      https://www.cyclingnews.com/races/olympic-games-2021/men-s-individual-time-trial/live-report/)

tokyo2020-women-itt: &tokyo2020-women-itt
  rider: dygert
  rider_name: Chloe Dygert
  course: tokyo2020-women-itt
  date: 2021-07-28
  start_time:
    value: "after 11:30 JST"
    source: >
      25 starters from 11:30 local time (UCI report,
      https://uci.org/article/tokyo-2020-van-vleuten-and-roglic-take-revenge-in-the-individual-time-trial/3bTfYCtLDT1w6kUEzksg3N)
  temperature_c:
    value: 25
    sd: 3
    source: >
      forecast "around 25 C for when the time trials are on" (Cyclingnews live
      report, https://www.cyclingnews.com/races/olympic-games-2021/women-s-individual-time-trial/live-report/);
      "very hot conditions" (https://voxwomen.com/ttresults/)
  sea_level_pressure_hpa:
    value: 1008
    sd: 6
    assumed: not reported; as for the men's race the same day
  relative_humidity_pct:
    value: 70
    sd: 15
    assumed: not reported; as for the men's race the same day
  wind_speed_mps:
    value: 0
    sd: 2
    assumed: not reported; planned for calm, half-normal spread as for the men
  wind_from_deg:
    value: 0
    low: 0
    high: 360
    assumed: not reported; any direction
  road:
    value: dry
    source: >
      the women "look likely to escape any threat of rain", forecast for late
      afternoon (Cyclingnews live report); no rain was reported during the race

flanders2021-men-itt: &flanders2021-men-itt
  rider: ganna
  rider_name: Filippo Ganna
  course: flanders2021-men-itt
  date: 2021-09-19
  start_time:
    value: "16:05:30 CEST"
    source: >
      start list, Ganna last man off (Cyclingnews live report,
      https://cyclingnews.com/races/uci-road-world-championships-2021/men-elite-individual-time-trial/live-report)
  temperature_c:
    value: 20
    sd: 3
    assumed: >
      not reported as a number; "a warm day in Belgium" (VeloNews gallery,
      https://www.velonews.com/gallery/gallery-2021-elite-mens-world-championship-individual-time-trial/);
      a warm mid-September afternoon on the Belgian coast
  sea_level_pressure_hpa:
    value: 1015
    sd: 8
    assumed: not reported; a settled day, with the spread of a day's synoptic pressure
  relative_humidity_pct:
    value: 65
    sd: 15
    assumed: not reported
  wind_speed_mps:
    value: 0
    sd: 0
    assumed: >
      not reported; the course is an elevation profile without coordinates, so no
      wind can be applied to it and none is sampled (its effect is not in the interval)
  wind_from_deg:
    value: 0
    sd: 0
    assumed: the course has no headings; unused
  road:
    value: dry
    assumed: no rain was reported in the race reports
