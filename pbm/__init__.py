"""pbm-harness core: scenario catalog, the request/result protocol, the runner and the CLI.

Data flows one way::

    scenario (TOML) --load--> Scenario --request()--> Request --Implementation.run--> Result
        --comparisons.evaluate--> Record (values, truth, metrics) --reports--> HTML / JSON
"""

__version__ = "0.1.0"
