"""The world's errors: what a real arm, camera and payload get wrong, seeded and bounded.

An :class:`ErrorSpec` holds half-widths (every error is drawn inside ``±value``, so the robust
boxes of section 5 have a definite bound to cover); an :class:`ErrorModel` is one seeded draw
of it for one episode. The simulator applies it in four places and nowhere else:

* the plant (:meth:`ErrorModel.apply_plant`): link masses and inertias, joint viscous and
  Coulomb friction and rotor armature scaled per link/joint by factors in ``1 ± value``, and a
  payload on the last link. The controller keeps its nominal model (it loads the file itself).
* the encoders (:meth:`ErrorModel.corrupt_joints`): a constant bias per joint on ``q`` plus
  uniform noise on ``q`` and ``q̇`` every cycle. The bias is a calibration error of the joint's
  zero: the axis servo closes its loop on the same encoder the controller reads (the
  simulator gives it the controller's reference less the bias), so the bias moves where the
  links are (the TCP, the camera) and not how they are driven. (Before, the servo tracked the
  biased reference with the true angle: 1 mrad became a constant 0.6 N m fighting the
  command, a ~1 rad/s² acceleration error on the base joint that no arm has.)
* the camera timing (:meth:`ErrorModel.frame_timing`): per-frame latency jitter, dropped
  frames, and an error on the capture time stamped on a frame.
* the detector (:meth:`ErrorModel.corrupt_pixel`): a pixel bias that drifts at the rate bias
  (a triangle wave inside ``±pixel_bias_px`` whose slope is ``±pixel_rate_bias_px_s``) plus
  uniform noise per detection.

A spec is the ``[errors]`` table of a scenario TOML, or a file of its own (the same keys at top
level or under ``[errors]``); ``preset = "within"`` (or ``"beyond"``) starts from a built-in
preset, and ``scale`` multiplies every magnitude. The built-in ``within`` is the case study's
design envelope; ``beyond`` is 2.5 times it.
"""

from __future__ import annotations

import math
import os
import tomllib
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from reactive_dsl.errors import ScenarioError

#: Names accepted by ``--errors`` besides a file.
PRESETS = ("none", "within", "beyond")
#: How much larger than ``within`` the ``beyond`` preset is.
BEYOND_FACTOR = 2.5
#: Radius of the sphere the payload's inertia is computed for, m.
PAYLOAD_RADIUS_M = 0.03


class ErrorSpec(BaseModel):
    """Half-widths of every error the simulator can apply (0 = off). Units in the names."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    encoder_bias_rad: float = Field(0.0, ge=0.0, allow_inf_nan=False)
    encoder_noise_rad: float = Field(0.0, ge=0.0, allow_inf_nan=False)
    velocity_noise_rad_s: float = Field(0.0, ge=0.0, allow_inf_nan=False)
    pixel_bias_px: float = Field(0.0, ge=0.0, allow_inf_nan=False)
    pixel_noise_px: float = Field(0.0, ge=0.0, allow_inf_nan=False)
    pixel_rate_bias_px_s: float = Field(0.0, ge=0.0, allow_inf_nan=False)
    latency_jitter_s: float = Field(0.0, ge=0.0, allow_inf_nan=False)
    frame_drop: float = Field(0.0, ge=0.0, le=0.9, allow_inf_nan=False)
    timestamp_error_s: float = Field(0.0, ge=0.0, allow_inf_nan=False)
    mass_scale: float = Field(0.0, ge=0.0, lt=0.9, allow_inf_nan=False)
    inertia_scale: float = Field(0.0, ge=0.0, lt=0.9, allow_inf_nan=False)
    friction_scale: float = Field(0.0, ge=0.0, lt=1.0, allow_inf_nan=False)
    armature_scale: float = Field(0.0, ge=0.0, lt=1.0, allow_inf_nan=False)
    payload_kg: float = Field(0.0, ge=0.0, allow_inf_nan=False)

    def scaled(self, factor: float) -> ErrorSpec:
        """Every magnitude times ``factor`` (probabilities and fractions capped below 1)."""
        if not (factor >= 0.0 and math.isfinite(factor)):
            raise ScenarioError(f"error scale must be a finite number >= 0, got {factor}")
        caps = {"frame_drop": 0.9, "mass_scale": 0.89, "inertia_scale": 0.89}
        caps |= {"friction_scale": 0.99, "armature_scale": 0.99}
        data = {}
        for k, v in self.model_dump().items():
            data[k] = min(v * factor, caps[k]) if k in caps else v * factor
        return ErrorSpec(**data)

    @property
    def any(self) -> bool:
        return any(v > 0.0 for v in self.model_dump().values())


WITHIN = ErrorSpec(
    encoder_bias_rad=1e-3,
    encoder_noise_rad=1e-4,
    velocity_noise_rad_s=3e-4,
    pixel_bias_px=5.0,
    pixel_noise_px=2.0,
    pixel_rate_bias_px_s=3.0,
    latency_jitter_s=0.010,
    frame_drop=0.05,
    timestamp_error_s=0.002,
    mass_scale=0.10,
    inertia_scale=0.10,
    friction_scale=0.30,
    armature_scale=0.10,
    payload_kg=0.2,
)
BEYOND = WITHIN.scaled(BEYOND_FACTOR)


def preset(name: str) -> ErrorSpec:
    """A built-in spec by name: ``none``, ``within`` or ``beyond``."""
    if name == "none":
        return ErrorSpec()
    if name == "within":
        return WITHIN
    if name == "beyond":
        return BEYOND
    raise ScenarioError(f"unknown error preset '{name}' (presets: {', '.join(PRESETS)})")


def spec_from_table(table: dict[str, Any], where: str = "<errors>") -> ErrorSpec:
    """An :class:`ErrorSpec` from a TOML table: optional ``preset`` and ``scale``, then fields.

    Fields given explicitly replace the preset's (before ``scale`` multiplies everything).

    Raises:
        ScenarioError: An unknown preset or key, or a value out of its range.
    """
    table = dict(table)
    base = table.pop("preset", "none")
    scale = table.pop("scale", 1.0)
    if not isinstance(base, str):
        raise ScenarioError(f"{where}: field 'preset' must be a name ({', '.join(PRESETS)})")
    if isinstance(scale, bool) or not isinstance(scale, int | float):
        raise ScenarioError(f"{where}: field 'scale' must be a number")
    try:
        spec = preset(base)
    except ScenarioError as e:
        raise ScenarioError(f"{where}: {e}") from None
    try:
        spec = ErrorSpec(**(spec.model_dump() | table))
    except ValidationError as e:
        err = e.errors()[0]
        field = ".".join(str(x) for x in err["loc"])
        raise ScenarioError(f"{where}: field '{field}': {err['msg']}") from None
    return spec.scaled(float(scale))


def load_errors(name_or_path: str | os.PathLike[str]) -> ErrorSpec:
    """``--errors``: a preset name, or a TOML file (keys at top level or under ``[errors]``).

    Raises:
        ScenarioError: Unknown name, unreadable or invalid file.
    """
    s = str(name_or_path)
    if s in PRESETS:
        return preset(s)
    path = Path(s)
    if not path.is_file():
        raise ScenarioError(
            f"unknown errors '{s}': not a file and not a preset ({', '.join(PRESETS)})"
        )
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(f"{path}: cannot read the error file: {e}") from e
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{path}: invalid TOML: {e}") from e
    table = data.get("errors", data)
    if not isinstance(table, dict):
        raise ScenarioError(f"{path}: [errors] must be a table")
    return spec_from_table(table, str(path))


def check_errors_option(errors: str | None, scale: float) -> None:
    """Validate ``--errors`` and ``--error-scale`` before anything runs.

    Raises:
        ScenarioError: An unknown preset, a bad file, or a bad scale.
    """
    spec = load_errors(errors) if errors is not None else ErrorSpec()
    spec.scaled(scale)


_PLANT_FIELDS = ("body_mass", "body_inertia", "dof_damping", "dof_frictionloss", "dof_armature")


def arm_bodies(model: Any, joints: list[int]) -> np.ndarray:
    """Body ids of the arm: the subtree of its first joint's body (links, hand, fingers)."""
    return subtree(model, int(model.jnt_bodyid[joints[0]]))


def subtree(model: Any, root: int) -> np.ndarray:
    """Body ids of ``root`` and every body below it."""
    out = []
    for b in range(model.nbody):
        c = b
        while c > 0 and c != root:
            c = int(model.body_parentid[c])
        if c == root:
            out.append(b)
    return np.array(out)


class FrameTiming(NamedTuple):
    """What the error model does to one camera frame (unpacks as a tuple)."""

    dropped: bool
    latency_s: float
    stamp_error_s: float


class ErrorModel:
    """One seeded draw of an :class:`ErrorSpec` for one episode (the same seed, the same world).

    Constant errors (biases, parameter factors, the phase of the pixel drift) are drawn at
    construction; noise comes from separate generators, so whether a run renders the camera or
    not does not change the encoder noise it sees. :meth:`reset` restarts the noise streams.

    Args:
        spec: Magnitudes.
        seed: Seed of every draw.
        n: Number of arm joints.
    """

    def __init__(self, spec: ErrorSpec, seed: int, n: int) -> None:
        self.spec = spec
        self.seed = int(seed)
        self.n = n
        rng = np.random.default_rng([self.seed, 14, 0])
        s = spec
        self.q_bias = rng.uniform(-1.0, 1.0, n) * s.encoder_bias_rad
        self.pixel_bias0 = rng.uniform(-1.0, 1.0, 2) * s.pixel_bias_px
        self.pixel_rate_sign = rng.choice([-1.0, 1.0], 2)
        self._unit = rng.uniform(-1.0, 1.0, 4 * 64)  # parameter factors, one per link/joint
        self._noise_buf = np.zeros(n)
        self.reset()

    def reset(self) -> None:
        self._rng_joint = np.random.default_rng([self.seed, 14, 1])
        self._rng_pixel = np.random.default_rng([self.seed, 14, 2])
        self._rng_frame = np.random.default_rng([self.seed, 14, 3])

    # ------------------------------------------------------------------ plant
    @staticmethod
    def plant_parameters(model: Any) -> dict[str, np.ndarray]:
        """Copies of the parameters :meth:`apply_plant` changes (to restore them)."""
        return {k: getattr(model, k).copy() for k in _PLANT_FIELDS}

    @staticmethod
    def restore_plant(model: Any, saved: dict[str, np.ndarray]) -> None:
        """Put back what :meth:`plant_parameters` saved."""
        for k, v in saved.items():
            getattr(model, k)[:] = v

    def factors(self, kind: int, count: int, half_width: float) -> np.ndarray:
        """Per-item factors ``1 + half_width U(-1, 1)`` of parameter family ``kind``."""
        u = self._unit[kind * 64 : kind * 64 + count]
        if count > 64:
            u = np.resize(u, count)
        return 1.0 + half_width * u

    def apply_plant(
        self, model: Any, arm_bodies: np.ndarray, arm_dofs: np.ndarray, payload_body: int
    ) -> dict[str, Any]:
        """Scale the plant's parameters in ``model`` (a ``mujoco.MjModel``) in place.

        Args:
            model: The simulator's model (never the controller's).
            arm_bodies: Body ids of the arm's links (their masses and inertias are scaled).
            arm_dofs: Dof addresses of the arm's joints (friction and armature scaled).
            payload_body: Body that carries the payload (the last link).

        Returns:
            The factors drawn, for the record.
        """
        s = self.spec
        nb, nd = len(arm_bodies), len(arm_dofs)
        fm = self.factors(0, nb, s.mass_scale)
        fi = self.factors(1, nb, s.inertia_scale)
        ff = self.factors(2, nd, s.friction_scale)
        fa = self.factors(3, nd, s.armature_scale)
        model.body_mass[arm_bodies] *= fm
        model.body_inertia[arm_bodies] *= fi[:, None]
        model.dof_damping[arm_dofs] *= ff
        model.dof_frictionloss[arm_dofs] *= ff
        model.dof_armature[arm_dofs] *= fa
        if s.payload_kg > 0.0:
            # a solid sphere at the link's centre of mass: mass and its (small) inertia
            model.body_mass[payload_body] += s.payload_kg
            model.body_inertia[payload_body] += 0.4 * s.payload_kg * PAYLOAD_RADIUS_M**2
        return {
            "mass_factors": fm.round(4).tolist(),
            "inertia_factors": fi.round(4).tolist(),
            "friction_factors": ff.round(4).tolist(),
            "armature_factors": fa.round(4).tolist(),
        }

    # ------------------------------------------------------------------ encoders
    def corrupt_joints(self, q: np.ndarray, dq: np.ndarray) -> None:
        """Add the encoder bias and this cycle's noise to measured ``q``, ``dq`` (in place)."""
        s, buf, rng = self.spec, self._noise_buf, self._rng_joint
        q += self.q_bias
        if s.encoder_noise_rad > 0.0:
            rng.random(out=buf)
            buf -= 0.5
            buf *= 2.0 * s.encoder_noise_rad
            q += buf
        if s.velocity_noise_rad_s > 0.0:
            rng.random(out=buf)
            buf -= 0.5
            buf *= 2.0 * s.velocity_noise_rad_s
            dq += buf

    # ------------------------------------------------------------------ camera
    def frame_timing(self, nominal_latency_s: float) -> FrameTiming:
        """Drop, latency and capture-stamp error of the next frame."""
        s, rng = self.spec, self._rng_frame
        u = rng.random(3)
        dropped = bool(s.frame_drop > 0.0 and u[0] < s.frame_drop)
        latency = max(0.0, nominal_latency_s + s.latency_jitter_s * (2.0 * u[1] - 1.0))
        return FrameTiming(dropped, latency, s.timestamp_error_s * (2.0 * u[2] - 1.0))

    def pixel_bias(self, t: float) -> tuple[float, float]:
        """The detector's bias at time ``t``, px: a drift at the rate bias inside the bias bound.

        A triangle wave of amplitude ``pixel_bias_px`` and slope ``±pixel_rate_bias_px_s``
        starting from the drawn bias; with no rate bias it is the drawn constant.
        """
        b, r = self.spec.pixel_bias_px, self.spec.pixel_rate_bias_px_s
        out = []
        for i in range(2):
            b0 = float(self.pixel_bias0[i])
            if r <= 0.0 or b <= 0.0:
                out.append(b0)
                continue
            # position on a 4b-long cycle: -b -> b -> -b, unfolded
            phase = (b0 + b) + self.pixel_rate_sign[i] * r * t
            phase %= 4.0 * b
            out.append(phase - b if phase <= 2.0 * b else 3.0 * b - phase)
        return out[0], out[1]

    def corrupt_pixel(self, t: float, u: float, v: float) -> tuple[float, float]:
        """A detection's centre as the detector reports it at capture time ``t``, px."""
        bu, bv = self.pixel_bias(t)
        nz = self.spec.pixel_noise_px
        if nz > 0.0:
            e = self._rng_pixel.random(2)
            bu += nz * (2.0 * e[0] - 1.0)
            bv += nz * (2.0 * e[1] - 1.0)
        return u + bu, v + bv

    # ------------------------------------------------------------------ record
    def in_force(self) -> dict[str, Any]:
        """Magnitudes in force and the constant draws, JSON-ready (for ``summary.json``)."""
        return {
            **{k: round(v, 9) for k, v in self.spec.model_dump().items()},
            "seed": self.seed,
            "encoder_bias_drawn_rad": self.q_bias.round(6).tolist(),
            "pixel_bias_drawn_px": self.pixel_bias0.round(3).tolist(),
        }
