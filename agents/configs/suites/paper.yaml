# The paper's maps: the indoor map and the two scenarios of figure 9.
description: maps of the seed paper (indoor, fig. 9 scenarios 1 and 2)
scenarios: [indoor, fig9_s1, fig9_s2]
