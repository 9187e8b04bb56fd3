"""Compiled (numba) kernels of the simulation's sensing and command: the pads' contact forces
read from MuJoCo's constraint forces (`pad_forces`, for ``MujocoRobot``'s force sensors) and the
command clipped into the actuators' range (`command_clip`). Their references are the NumPy
paths of `wbc.sim.mujoco_backend`; tests compare both."""

from __future__ import annotations

import math

from wbc.kernels import njit

__all__ = ["command_clip", "pad_forces"]


@njit
def pad_forces(geom, efc_address, dim, efc_force, floor, pad_slot, pyramidal, out):
    """Per force-sensor pad, the sum of the normal forces of its floor contacts (negative
    normals count 0), as ``mj_contactForce`` gives them: ``out`` (pads,) is overwritten.

    ``geom`` (ncon, 2), ``efc_address``, ``dim``: the contacts; ``efc_force``: the constraint
    forces; ``pad_slot[geom]``: the pad's index in ``out`` or −1; ``pyramidal``: the friction
    cone (the normal force is then the sum of the ``2 (dim − 1)`` pyramid edges).
    """
    for i in range(out.shape[0]):
        out[i] = 0.0
    for i in range(geom.shape[0]):
        g0 = geom[i, 0]
        g1 = geom[i, 1]
        if g0 == floor:
            other = g1
        elif g1 == floor:
            other = g0
        else:
            continue
        slot = pad_slot[other]
        if slot < 0:
            continue
        adr = efc_address[i]
        f = 0.0
        if adr >= 0:
            if pyramidal and dim[i] > 1:
                for k in range(2 * (dim[i] - 1)):
                    f += efc_force[adr + k]
            else:
                f = efc_force[adr]
        if not 0.0 > f:
            out[slot] += f



@njit
def command_clip(q, lo, hi, tol, ctrl, act, clipped):
    """``ctrl[act] = clip(q, lo, hi)`` and ``clipped += (q beyond [lo, hi] by more than tol)``;
    returns how many joints were beyond, or −1 (nothing written) if ``q`` is not finite."""
    n = q.shape[0]
    for i in range(n):
        if not math.isfinite(q[i]):
            return -1
    out = 0
    for i in range(n):
        v = q[i]
        if v < lo[i] - tol or v > hi[i] + tol:
            clipped[i] += 1
            out += 1
        if v < lo[i]:
            v = lo[i]
        if v > hi[i]:
            v = hi[i]
        ctrl[act[i]] = v
    return out

