# The benchmark's two fixed suites (docs/benchmark.md). Fixed with the course generator's
# version below (nauts_drake.world.courses.GENERATOR_VERSION) before any NAUTS variant was scored
# on `test`. Tuning, defaults and ablations use `dev` only; `test` is run once per choice, and
# docs/benchmark.md counts how often it was run. Course c, repeat r runs with scenario seed
# c + 100000 r (nauts_drake.jobs.bench.TrialSeed). The seed lists are those fixed with version 1
# (4097c07); version 2 only widened the terrain around the same routes and sections, and
# version 3 only adds the ride limit (nauts_drake.world.courses.RIDE_LIMIT), version 4 only the
# edge rule (nauts_drake.world.courses.EDGE_MARGIN).
generator_version: 4
dev:
  courses: [1000, 1001, 1002, 1003, 1004, 1005, 1006, 1007, 1008, 1009, 1010, 1011, 1012, 1013, 1014, 1015, 1016, 1017, 1018, 1019, 1020, 1021, 1022, 1023, 1024, 1025, 1026, 1027, 1028, 1029]
  repeats: 1
test:
  courses: [2000, 2001, 2002, 2003, 2004, 2005, 2006, 2007, 2008, 2009, 2010, 2011, 2012, 2013, 2014, 2015, 2016, 2017, 2018, 2019, 2020, 2021, 2022, 2023, 2024, 2025, 2026, 2027, 2028, 2029, 2030, 2031, 2032, 2033, 2034, 2035, 2036, 2037, 2038, 2039]
  repeats: 1
