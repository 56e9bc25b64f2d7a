"""Pure numerics of the controller: invariant and robust bounds, OTG, the QP, compliance.

Nothing here knows the language or the simulator (see ``docs/architecture.md``).
"""
