"""The table under the hand and the hand's geometry, read from a MuJoCo scene.

:func:`support_surface` gives what the compiler's support row
(``reactive_dsl.compile.families.support``) needs: the top of the highest fixed, collidable
surface below the hand at the start pose (a table, else the floor), and the corners of the
bounding boxes of every collidable geom the TCP's body carries (the hand, its fingers at the
start opening, a camera housing), in the TCP frame. Boxes are exact; other shapes are bounded
by their own axis-aligned box (MuJoCo's ``geom_aabb``), which errs on the safe side.
"""

from __future__ import annotations

import itertools
from typing import Any, NamedTuple

import numpy as np

from reactive_dsl.sim.errors import subtree

_SIGNS = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))


class SceneSupport(NamedTuple):
    """The table under the hand: its top (world z, m), the hand's points in the TCP frame
    (``(k, 3)`` as tuples, m) and the loose objects' tops above their origins (``(name,
    height)`` pairs, m)."""

    top_z: float
    points: tuple[tuple[float, float, float], ...]
    objects: tuple[tuple[str, float], ...] = ()


def frame_pose(mujoco: Any, m: Any, d: Any, name: str) -> tuple[int, np.ndarray, np.ndarray]:
    """``(body, position, rotation)`` of the scene frame ``name`` (a site, body or camera)."""
    O = mujoco.mjtObj
    i = mujoco.mj_name2id(m, O.mjOBJ_SITE, name)
    if i >= 0:
        return int(m.site_bodyid[i]), d.site_xpos[i].copy(), d.site_xmat[i].reshape(3, 3).copy()
    i = mujoco.mj_name2id(m, O.mjOBJ_BODY, name)
    if i >= 0:
        return i, d.xpos[i].copy(), d.xmat[i].reshape(3, 3).copy()
    i = mujoco.mj_name2id(m, O.mjOBJ_CAMERA, name)
    if i >= 0:
        return int(m.cam_bodyid[i]), d.cam_xpos[i].copy(), d.cam_xmat[i].reshape(3, 3).copy()
    raise KeyError(f"the scene has no site, body or camera '{name}'")


def _collidable(m: Any, g: int) -> bool:
    return bool(m.geom_contype[g] or m.geom_conaffinity[g])


def geom_corners(m: Any, d: Any, g: int) -> np.ndarray:
    """World positions of the 8 corners of geom ``g``'s bounding box, ``(8, 3)``."""
    R = d.geom_xmat[g].reshape(3, 3)
    center, half = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
    local = center + _SIGNS * half
    return d.geom_xpos[g] + local @ R.T


def hand_points(mujoco: Any, m: Any, d: Any, tcp: str) -> tuple[np.ndarray, float]:
    """Corners of the collidable geoms on the TCP's body and below it, in the TCP frame
    ``(k, 3)``, and the lowest world z among them in the current state."""
    body, p, R = frame_pose(mujoco, m, d, tcp)
    bodies = {int(b) for b in subtree(m, body)}
    pts = [
        geom_corners(m, d, g)
        for g in range(m.ngeom)
        if int(m.geom_bodyid[g]) in bodies and _collidable(m, g)
    ]
    if not pts:
        return np.zeros((0, 3)), float(p[2])
    world = np.concatenate(pts)
    return (world - p) @ R, float(world[:, 2].min())


def surface_top(mujoco: Any, m: Any, d: Any, g: int) -> float | None:
    """World height of geom ``g``'s top if it is a horizontal support (an upright plane or a
    solid), else None (a tilted plane)."""
    if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
        normal = d.geom_xmat[g].reshape(3, 3)[:, 2]
        return float(d.geom_xpos[g, 2]) if normal[2] > 0.999 else None
    return float(geom_corners(m, d, g)[:, 2].max())


def object_tops(mujoco: Any, m: Any, d: Any, loose: np.ndarray) -> tuple[tuple[str, float], ...]:
    """``(name, height)`` of every named body with loose collidable geoms on it or below it:
    the height of their highest point above the body's origin, m (``loose``: per geom, True
    for bodies that move on their own joints, the objects a task may target)."""
    out = []
    for b in range(1, m.nbody):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)
        if not name:
            continue
        bodies = {int(c) for c in subtree(m, b)}
        tops = [
            geom_corners(m, d, g)[:, 2].max()
            for g in range(m.ngeom)
            if loose[g] and int(m.geom_bodyid[g]) in bodies and _collidable(m, g)
        ]
        if tops:
            out.append((name, float(max(tops) - d.xpos[b, 2])))
    return tuple(out)


def support_surface(
    mujoco: Any, m: Any, d: Any, tcp: str, fixed: np.ndarray, loose: np.ndarray | None = None
) -> SceneSupport | None:
    """The table under the hand in the scene's current state (its start pose), or None.

    Args:
        mujoco: The ``mujoco`` module. m, d: The scene's model and data (after a forward).
        tcp: The scene's name of the TCP frame (a site, body or camera).
        fixed: Per geom, True for the fixed scene (the world and bodies welded to it, not the
            arm's base or free objects).
        loose: Per geom, True for the objects (bodies on their own joints), whose tops
            :func:`object_tops` reads; None: none.

    Returns:
        The highest collidable fixed surface whose top is below the hand's lowest point, with
        the hand's points and the objects' tops; None if the scene has no such surface.
    """
    points, lowest = hand_points(mujoco, m, d, tcp)
    best = None
    for g in range(m.ngeom):
        if not fixed[g] or not _collidable(m, g):
            continue
        top = surface_top(mujoco, m, d, g)
        if top is not None and top < lowest and (best is None or top > best):
            best = top
    if best is None:
        return None
    pts = tuple(tuple(float(c) for c in o) for o in np.unique(np.round(points, 6), axis=0))
    objects = () if loose is None else object_tops(mujoco, m, d, loose)
    return SceneSupport(top_z=float(best), points=pts, objects=objects)
