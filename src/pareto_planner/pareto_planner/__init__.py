"""pareto_planner: trajectory design of Eq. (23) by trapezoidal collocation, and its node."""
