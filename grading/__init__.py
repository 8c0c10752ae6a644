"""Grade student implementations of the lecture models: protocol, sandbox, rubric, scoring, feedback.

``pbm grade SUBMISSION...`` (:mod:`grading.cli`) is the entry point; ``docs/protocol.md`` is the
protocol a submission speaks and ``docs/grading.md`` the guide for course staff.
"""

__version__ = "1"
