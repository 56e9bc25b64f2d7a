"""One module per lint rule; each defines ``RULE``. Registered in ``reactive_dsl.lint.registry``."""
