"""Kinematics in the reference-foot frame: everything the controller regulates, for one ``q``.

The reference frame is the sole frame of the reference foot (left by default, switchable):
origin at the sole centre, x forward, z up. With ``p``, ``R`` world placements and ``J``
world-aligned Jacobians (LOCAL_WORLD_ALIGNED: linear velocity of the frame origin, angular
velocity, both in world axes), a point ``x`` and a frame ``F`` in the reference frame ``L`` are

    x_L = R_Lᵀ (x − p_L)                     J_x,L = R_Lᵀ (J_x − J_v,L + [x − p_L]× J_ω,L)
    R_LF = R_Lᵀ R_F                          J_ω,LF = R_Lᵀ (J_ω,F − J_ω,L)

so the floating base drops out and only the joint columns are kept. One ``update(q)`` runs
Pinocchio's kinematics once (joint placements, joint Jacobians, CoM and its Jacobian); every
query after it is a few small products, cached until the next update. The compiled path
(``wbc.model.compiled``) computes the same from Pinocchio's joint Jacobians ``data.J`` (world frame)
directly: per joint column, ``J_F,L = R_Lᵀ (m_F − m_L) [v + ω × p_F; ω]`` with ``m_F``, ``m_L``
1 where the joint moves the frame, the reference sole (the columns both chains share cancel,
the base drops out), and ``J_com,L = R_Lᵀ (J_com − m_L (v + ω × c))``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wbc import kernels
from wbc.exceptions import WbcError
from wbc.model import compiled
from wbc.model.robot import SIDES, RobotModel
from wbc.model.so3 import skew

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def support_mask(robot: RobotModel, fid: int) -> np.ndarray:
    """(n,): 1 for the joints that move frame ``fid`` (its chain from the base), 0 elsewhere."""
    model = robot.model
    mask = np.zeros(robot.n)
    for jid in model.supports[model.frames[fid].parentJoint]:
        joint = model.joints[jid]
        for v in range(joint.idx_v, joint.idx_v + joint.nv):
            if v >= 6:  # the free-flyer's columns are not joints
                mask[v - 6] = 1.0
    return mask


class Kinematics:
    """Per-tick kinematic quantities of a robot, expressed in the reference sole frame.

    ``jit``: compute the reference-frame quantities with the compiled kernels of
    ``wbc.model.compiled`` (one call per update for the CoM and both soles, one per other queried
    frame, straight from Pinocchio's joint Jacobians); False is the plain NumPy path, None the
    default (compiled when numba is available). Both agree to rounding. The arrays the queries
    return are only valid until the next ``update`` (the compiled path overwrites them in
    place): copy what you keep.
    """

    def __init__(self, robot: RobotModel, reference_foot: str = "left", *, jit: bool | None = None):
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.jit = kernels.resolve(jit)
        self._q_full = pin.neutral(robot.model)
        self.q = np.zeros(robot.n)
        self._sole_id = {side: robot.frame_id(robot.feet[side].sole_frame) for side in SIDES}
        self._jacobians: dict[int, np.ndarray] = {}
        self._poses: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._fids: dict[str, int] = {}
        # Views into Pinocchio's data (stable: Data never reallocates) and per-frame support
        # masks, for the compiled path.
        data = self.data
        self._J_world = data.J
        self._Jcom_world = data.Jcom
        self._com_world = data.com[0]
        self._frame_views: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        # compiled path: per queried frame, (R, p) and J buffers rewritten by each query
        self._frame_out: dict[int, tuple[tuple[np.ndarray, np.ndarray], np.ndarray]] = {}
        if self.jit:
            self._init_jit_buffers()
        self._updated = False
        self.set_reference_foot(reference_foot)

    def _init_jit_buffers(self) -> None:
        """The compiled path's output buffer and its views: CoM, J_com, then per sole R, p, J."""
        n = self.robot.n
        self._buf = np.empty(3 + 3 * n + 2 * (12 + 6 * n))
        self._buf_com = self._buf[0:3]
        self._buf_Jcom = self._buf[3 : 3 + 3 * n].reshape(3, n)
        self._sole_out: list[tuple[int, tuple[np.ndarray, np.ndarray], np.ndarray]] = []
        o = 3 + 3 * n
        for side in SIDES:
            R = self._buf[o : o + 9].reshape(3, 3)
            p = self._buf[o + 9 : o + 12]
            J = self._buf[o + 12 : o + 12 + 6 * n].reshape(6, n)
            self._sole_out.append((self._sole_id[side], (R, p), J))
            o += 12 + 6 * n
        (R_l, p_l, m_l), (R_r, p_r, m_r) = (self._views(self._sole_id[s]) for s in SIDES)
        self._sole_views = (R_l, p_l, R_r, p_r)
        self._sole_R = (self._sole_out[0][1][0], self._sole_out[1][1][0])
        self._com = self._buf_com
        self._Jcom = self._buf_Jcom
        # the caches as an update leaves them: the soles' entries only (copied, not rebuilt)
        self._sole_poses = {fid: pose for fid, pose, _ in self._sole_out}
        self._sole_jacobians = {fid: J for fid, _, J in self._sole_out}
        self._masks = np.stack([m_l, m_r])

    @property
    def reference_foot(self) -> str:
        """``"left"`` or ``"right"``: the foot whose sole frame everything is expressed in."""
        return self._ref

    @property
    def other_foot(self) -> str:
        """The foot that is not the reference."""
        return "right" if self._ref == "left" else "left"

    @property
    def q_full(self) -> np.ndarray:
        """Pinocchio configuration of the last update (identity base, then ``q``)."""
        return self._q_full

    def set_reference_foot(self, side: str) -> None:
        """Switch the reference foot (``"left"`` or ``"right"``)."""
        if side not in SIDES:
            raise WbcError(f"reference foot must be 'left' or 'right', got {side!r}")
        self._ref = side
        self._ref_id = self._sole_id[side]
        self._ref_index = SIDES.index(side)
        self._ref_views = self._views(self._ref_id)
        self._jacobians.clear()
        self._poses.clear()
        if self._updated:
            self._cache_reference()

    def _fid(self, name: str) -> int:
        fid = self._fids.get(name) if type(name) is str else None
        if fid is None:
            fid = self.robot.frame_id(name)
            self._fids[name] = fid
        return fid

    def _views(self, fid: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(R, p) views of the frame's world placement in ``data.oMf`` and its support mask
        (n,): 1 for the joint columns that move the frame."""
        views = self._frame_views.get(fid)
        if views is None:
            mask = support_mask(self.robot, fid)
            oMf = self.data.oMf[fid]
            views = (oMf.rotation, oMf.translation, mask)
            self._frame_views[fid] = views
        return views

    def update(self, q: np.ndarray) -> None:
        """Run the kinematics for joint vector ``q`` [rad], shape (n,)."""
        self.update_checked(self.robot.check_q(q))

    def update_checked(self, q: np.ndarray, reference: bool = True) -> None:
        """``update`` for a ``q`` already checked: float array (n,), finite. ``reference``
        False (compiled path): Pinocchio's pass alone, the caller runs the reference-frame
        kernel (``compiled.reference_update`` on `reference_arrays`, or `update_reference`)
        before any query (`wbc.controller.fused` runs it inside its own kernel)."""
        model, data = self.model, self.data
        if self.jit:
            compiled.copy_q(q, self.q, self._q_full)
            # the same: jacobianCenterOfMass(q) also runs the kinematics and the joint Jacobians
            pin.jacobianCenterOfMass(model, data, self._q_full, False)
            pin.updateFramePlacements(model, data)
            self._updated = True
            if reference:  # update_reference, inline (a method call is 5 % of this update)
                R_l, p_l, R_r, p_r = self._sole_views
                compiled.reference_update(
                    self._J_world, self._Jcom_world, self._com_world, R_l, p_l, R_r, p_r,
                    self._masks, self._ref_index, self._buf,
                )
            # the caches hold the soles' buffers (rewritten in place) and any other frame
            # queried since the last update, which is stale now
            if len(self._poses) != 2 or len(self._jacobians) != 2:
                self._poses = self._sole_poses.copy()
                self._jacobians = self._sole_jacobians.copy()
            return
        self.q[:] = q
        self._q_full[7:] = q
        pin.computeJointJacobians(model, data, self._q_full)
        pin.updateFramePlacements(model, data)
        pin.jacobianCenterOfMass(model, data, False)
        self._jacobians.clear()
        self._poses.clear()
        self._updated = True
        self._cache_reference()

    def update_reference(self) -> None:
        """Compiled path: the CoM and both soles in the reference sole frame from the last
        Pinocchio pass (what ``update_checked(q, reference=False)`` left out)."""
        R_l, p_l, R_r, p_r = self._sole_views
        compiled.reference_update(
            self._J_world, self._Jcom_world, self._com_world, R_l, p_l, R_r, p_r,
            self._masks, self._ref_index, self._buf,
        )

    def reference_arrays(self) -> tuple[np.ndarray, ...]:
        """Compiled path: the arrays of ``compiled.reference_update`` but the reference index,
        in its order (Pinocchio's joint and CoM Jacobians, CoM, the soles' world R, p, the
        support masks, the output buffer); each the same array for the object's life."""
        R_l, p_l, R_r, p_r = self._sole_views
        return (self._J_world, self._Jcom_world, self._com_world, R_l, p_l, R_r, p_r,
                self._masks, self._buf)

    def _cache_reference(self) -> None:
        if self.jit:
            R_l, p_l, R_r, p_r = self._sole_views
            compiled.reference_update(
                self._J_world, self._Jcom_world, self._com_world, R_l, p_l, R_r, p_r,
                self._masks, self._ref_index, self._buf,
            )
            self._cache_soles()
            return
        oMref = self.data.oMf[self._ref_id]
        self._R_ref = oMref.rotation.copy()
        self._p_ref = oMref.translation.copy()
        self._Rt_ref = self._R_ref.T.copy()
        J = pin.getFrameJacobian(self.model, self.data, self._ref_id, _LWA)
        self._Jv_ref = J[:3, 6:].copy()
        self._Jw_ref = J[3:, 6:].copy()
        com = self.data.com[0]
        self._com = self._Rt_ref @ (com - self._p_ref)
        Jc = self.data.Jcom[:, 6:]
        self._Jcom = self._Rt_ref @ (Jc - self._Jv_ref + skew(com - self._p_ref) @ self._Jw_ref)

    def _cache_soles(self) -> None:
        """Compiled path: the CoM and the soles' entries of the caches (views of ``_buf``),
        and only those."""
        self._com = self._buf_com
        self._Jcom = self._buf_Jcom
        self._poses = self._sole_poses.copy()
        self._jacobians = self._sole_jacobians.copy()

    def _check_updated(self) -> None:
        if not self._updated:
            raise WbcError("Kinematics.update(q) must be called before querying kinematics")

    def _frame_jit(self, fid: int) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray]:
        """Pose and Jacobian of a frame, both at once (compiled path), into the caches.

        Each frame has its own buffers, allocated at its first query and rewritten in place
        by the first query after each update (no allocation per tick); a sole's are those of
        ``update`` (the same kernel on the same data: the same values)."""
        out = self._frame_out.get(fid)
        if out is None:
            J = self._sole_jacobians.get(fid)
            if J is not None:
                out = (self._sole_poses[fid], J)
            else:
                out = ((np.empty((3, 3)), np.empty(3)), np.empty((6, self.robot.n)))
            self._frame_out[fid] = out
        (R, p), J = out
        R_f, p_f, mask_f = self._views(fid)
        R_ref, p_ref, mask_ref = self._ref_views
        compiled.reference_frame(self._J_world, mask_f, mask_ref, R_f, p_f, R_ref, p_ref, R, p, J)
        self._poses[fid] = out[0]
        self._jacobians[fid] = J
        return out

    def frame(self, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``frame_pose`` and ``frame_jacobian`` of a named frame in one query: ``(R, p, J)``
        (one compiled call for both on the compiled path, as a frame task needs them)."""
        self._check_updated()
        fid = self._fid(name)
        J = self._jacobians.get(fid)
        pose = self._poses.get(fid)
        if J is None or pose is None:
            if self.jit:
                pose, J = self._frame_jit(fid)
            else:
                pose, J = self.frame_pose(name), self.frame_jacobian(name)
        return pose[0], pose[1], J

    def frame_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Pose of a named frame in the reference sole frame: ``(R (3, 3), p (3,) [m])``."""
        self._check_updated()
        fid = self._fid(name)
        pose = self._poses.get(fid)
        if pose is None:
            if self.jit:
                return self._frame_jit(fid)[0]
            oMf = self.data.oMf[fid]
            pose = (self._Rt_ref @ oMf.rotation, self._Rt_ref @ (oMf.translation - self._p_ref))
            self._poses[fid] = pose
        return pose

    def rotation_operands(self, name: str) -> tuple[np.ndarray, np.ndarray] | None:
        """``(R_F, R_L)``: the world rotations (views) of frame ``name`` and of the reference
        sole, whose ``R_Lᵀ R_F`` is ``frame_pose(name)[0]`` on the compiled path (the sum of
        `compiled.reference_frame`), for a kernel that needs only the rotation; None when
        that pose is computed already or the path is NumPy's (then ask `frame_pose`)."""
        self._check_updated()
        fid = self._fid(name)
        if not self.jit or fid in self._poses:
            return None
        return self._views(fid)[0], self._ref_views[0]

    def frame_jacobian(self, name: str) -> np.ndarray:
        """Jacobian (6, n) of a named frame relative to the reference sole, in its axes.

        Rows 0-2: velocity of the frame origin [m/rad]; rows 3-5: angular velocity [1].
        """
        self._check_updated()
        fid = self._fid(name)
        J = self._jacobians.get(fid)
        if J is None:
            if self.jit:
                return self._frame_jit(fid)[1]
            Jw = pin.getFrameJacobian(self.model, self.data, fid, _LWA)
            p = self.data.oMf[fid].translation
            J = np.empty((6, self.robot.n))
            J[:3] = self._Rt_ref @ (
                Jw[:3, 6:] - self._Jv_ref + skew(p - self._p_ref) @ self._Jw_ref
            )
            J[3:] = self._Rt_ref @ (Jw[3:, 6:] - self._Jw_ref)
            self._jacobians[fid] = J
        return J

    def sole_rotations(self) -> tuple[np.ndarray, np.ndarray]:
        """Rotations (3, 3) of the left and the right sole in the reference sole frame."""
        if self.jit and self._updated:
            return self._sole_R
        feet = self.robot.feet
        return (self.frame_pose(feet["left"].sole_frame)[0],
                self.frame_pose(feet["right"].sole_frame)[0])

    def sole_pose(self, side: str) -> tuple[np.ndarray, np.ndarray]:
        """Pose of a sole frame (``"left"``/``"right"``) in the reference sole frame."""
        return self.frame_pose(self.robot.feet[side].sole_frame)

    def relative_foot_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Pose ``(R_rel, p_rel)`` of the other foot's sole in the reference sole frame."""
        if self.jit and self._updated:
            return self._sole_out[1 - self._ref_index][1]
        return self.sole_pose(self.other_foot)

    def relative_foot_jacobian(self) -> np.ndarray:
        """Jacobian (6, n) of the other sole relative to the reference sole, in its axes."""
        if self.jit and self._updated:
            return self._sole_out[1 - self._ref_index][2]
        return self.frame_jacobian(self.robot.feet[self.other_foot].sole_frame)

    def com(self) -> np.ndarray:
        """Whole-body centre of mass in the reference sole frame [m], shape (3,)."""
        self._check_updated()
        return self._com

    def com_jacobian(self) -> np.ndarray:
        """Jacobian (3, n) of the CoM relative to the reference sole, in its axes [m/rad]."""
        self._check_updated()
        return self._Jcom

    def world_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Pose of a frame in the model's world frame (base at the identity): for checks."""
        self._check_updated()
        oMf = self.data.oMf[self.robot.frame_id(name)]
        return oMf.rotation.copy(), oMf.translation.copy()

    def world_com(self) -> np.ndarray:
        """CoM in the model's world frame (base at the identity) [m]."""
        self._check_updated()
        return self.data.com[0].copy()
