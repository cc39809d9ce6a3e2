# Heading error budget (issue 6): breakdown, sensitivities, Monte Carlo, sweeps.
target_sources(maghead PRIVATE
  breakdown.cpp
  sensitivity.cpp
  monte_carlo.cpp
  sweep.cpp
  budget_input.cpp
  budget_model.cpp
)
