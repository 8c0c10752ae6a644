"""The lecture's models, one module each: everything the harness knows about a model lives in its
module's ``SPEC`` (a :class:`pbm.model.ModelSpec`): parameters, outputs, derived inputs, truths,
metrics, plot, schemes, mistake sites, hard-case criteria and its section of ``docs/protocol.md``.

The package is registered as one ``pbm.models`` entry point; :func:`pbm.registry.models` finds every
module here that defines ``SPEC``, so a new lecture model is one new module (plus its reference, a
scenario and a test).  Helpers shared by several models are in :mod:`models.common`.
"""
