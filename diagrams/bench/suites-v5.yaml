# The benchmark's suites for course generator version 5 (docs/benchmark.md, "Version 5").
# Version 5 draws the same routes and sections as version 4 for a seed and ripples the ground
# of some section types (nauts_drake.world.courses.RIPPLES; a candidate until its
# qualification starts: no row has run on it). The sizes come
# from the power calculation ("What the suites can detect"): ranking two negotiation settings
# whose scores differ by 0.1 takes about 90 courses at version 4's spread of paired score
# differences, so `dev` has 90 (version 4's 30 and 60 more) and `test` 90 (version 4's 40 and 50
# more). Fixed before any row ran on version 5: the qualification (the five demonstrators) runs
# on `dev` first, then on `test`, before any learned row. Course c, repeat r runs with
# scenario seed c + 100000 r (nauts_drake.jobs.bench.TrialSeed).
generator_version: 5
dev:
  courses: [1000, 1001, 1002, 1003, 1004, 1005, 1006, 1007, 1008, 1009, 1010, 1011, 1012, 1013, 1014, 1015, 1016, 1017, 1018, 1019, 1020, 1021, 1022, 1023, 1024, 1025, 1026, 1027, 1028, 1029, 1030, 1031, 1032, 1033, 1034, 1035, 1036, 1037, 1038, 1039, 1040, 1041, 1042, 1043, 1044, 1045, 1046, 1047, 1048, 1049, 1050, 1051, 1052, 1053, 1054, 1055, 1056, 1057, 1058, 1059, 1060, 1061, 1062, 1063, 1064, 1065, 1066, 1067, 1068, 1069, 1070, 1071, 1072, 1073, 1074, 1075, 1076, 1077, 1078, 1079, 1080, 1081, 1082, 1083, 1084, 1085, 1086, 1087, 1088, 1089]
  repeats: 1
test:
  courses: [2000, 2001, 2002, 2003, 2004, 2005, 2006, 2007, 2008, 2009, 2010, 2011, 2012, 2013, 2014, 2015, 2016, 2017, 2018, 2019, 2020, 2021, 2022, 2023, 2024, 2025, 2026, 2027, 2028, 2029, 2030, 2031, 2032, 2033, 2034, 2035, 2036, 2037, 2038, 2039, 2040, 2041, 2042, 2043, 2044, 2045, 2046, 2047, 2048, 2049, 2050, 2051, 2052, 2053, 2054, 2055, 2056, 2057, 2058, 2059, 2060, 2061, 2062, 2063, 2064, 2065, 2066, 2067, 2068, 2069, 2070, 2071, 2072, 2073, 2074, 2075, 2076, 2077, 2078, 2079, 2080, 2081, 2082, 2083, 2084, 2085, 2086, 2087, 2088, 2089]
  repeats: 1
