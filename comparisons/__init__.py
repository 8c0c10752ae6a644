"""Comparisons: analytic truths for every scenario, the theory behind each tolerance, and the
metrics that turn an implementation's :class:`~pbm.protocol.Result` into errors.

- :mod:`comparisons.truths` — the exact answer of each scenario (closed forms, 50-digit values,
  the Jacobi-elliptic torque-free solution, a tight ODE solution where nothing closed exists);
- :mod:`comparisons.theory` — the leading-order error the lecture's semi-implicit Euler must have at a
  given dt, from which pass/fail tolerances are derived;
- :mod:`comparisons.evaluate` — metrics and checks for one result.
"""
