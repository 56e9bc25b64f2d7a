"""Runtime: the embedding API (:class:`Interpreter`) and the simulated run behind ``rtask run``.

``Interpreter(program, robot).step(q, dq, measurements, t) -> Command`` is one control cycle of
Algorithm 1; :func:`run_program` drives the bundled MuJoCo scene with it.
"""

from reactive_dsl.runtime.interpreter import Command, Interpreter, Measurements, Status

__all__ = ["Command", "Interpreter", "Measurements", "Status"]
