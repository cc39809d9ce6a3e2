# budget: the heading error budget (issue 6): breakdown, sensitivities, Monte Carlo, sweeps. Uses core and geomag.
maghead_layer(budget
  SOURCES
    breakdown.cpp
    sensitivity.cpp
    monte_carlo.cpp
    sweep.cpp
    budget_input.cpp
    budget_model.cpp
  HEADERS
    budget.hpp
    budget_io.hpp
  USES core geomag
)
