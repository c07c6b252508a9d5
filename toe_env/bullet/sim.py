"""The simulator layer: one PyBullet client, bodies and joints known by name.

:class:`BulletSim` owns a :class:`pybullet_utils.bullet_client.BulletClient` (never the
global client), loads URDFs from the generated files (``urdf/`` of the repository or
``toe_env/urdf/`` of an install, :func:`toe_env.bullet.urdf_gen.urdf_dir`; or from
text generated for non-default parameters), and exposes what the walker and treadmill
layers need by name. ``close()`` disconnects and is safe to call more than once.
No Gymnasium here.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from dataclasses import dataclass

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from toe_env.bullet.params import SimParams
from toe_env.bullet.urdf_gen import urdf_dir


class URDFNotFoundError(FileNotFoundError):
    """A URDF file the simulator needs is not where it should be."""


def urdf_path(name: str) -> str:
    """Path of the generated file ``name`` (:func:`~toe_env.bullet.urdf_gen.urdf_dir`); a
    clear error if it is missing."""
    path = urdf_dir() / name
    if not path.is_file():
        raise URDFNotFoundError(
            f"URDF file {name!r} not found in {path.parent}; regenerate it with"
            " `python -m toe_env.bullet.urdf_gen` (in a checkout) or reinstall toe-env"
        )
    return str(path)


@contextlib.contextmanager
def _quiet_stdout():
    """Send file descriptor 1 to /dev/null for the duration (C-level prints included),
    so that a command's --json output on stdout stays parseable."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):  # no real stdout (e.g. captured): nothing to guard
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


@dataclass
class JointInfo:
    index: int
    name: str
    link_name: str
    kind: int
    lower: float
    upper: float


class Body:
    """A loaded multibody: joint and link indices by name."""

    def __init__(self, sim: BulletSim, uid: int):
        self.sim = sim
        self.uid = uid
        c = sim.client
        self.base_name = c.getBodyInfo(uid)[0].decode()
        self.joints: dict[str, JointInfo] = {}
        self.links: dict[str, int] = {self.base_name: -1}
        for j in range(c.getNumJoints(uid)):
            info = c.getJointInfo(uid, j)
            ji = JointInfo(j, info[1].decode(), info[12].decode(), info[2], info[8], info[9])
            self.joints[ji.name] = ji
            self.links[ji.link_name] = j
        self.link_names = {v: k for k, v in self.links.items()}

    def joint(self, name: str) -> int:
        try:
            return self.joints[name].index
        except KeyError:
            raise KeyError(f"{self.base_name} has no joint {name!r}; joints: {sorted(self.joints)}") from None

    def link(self, name: str) -> int:
        try:
            return self.links[name]
        except KeyError:
            raise KeyError(f"{self.base_name} has no link {name!r}; links: {sorted(self.links)}") from None


class BulletSim:
    """One physics client with the settings of :class:`SimParams`.

    Parameters
    ----------
    params: physics settings.
    gui: open the GUI (``render_mode="human"``) instead of a headless DIRECT client.
    """

    def __init__(self, params: SimParams | None = None, gui: bool = False):
        self.params = params or SimParams()
        self.params.validate()
        self.gui = gui
        with _quiet_stdout():  # pybullet's C code prints "argv[0]=" on connect
            self._client: BulletClient | None = BulletClient(pybullet.GUI if gui else pybullet.DIRECT)
        self.client_id = self.client._client
        c = self.client
        if gui:
            c.configureDebugVisualizer(c.COV_ENABLE_GUI, 0)
        c.resetSimulation()
        # Bound once: BulletClient builds a new partial on each attribute access.
        self.step_simulation = c.stepSimulation
        self.get_contact_points = c.getContactPoints
        self.get_joint_states = c.getJointStates
        self.get_link_state = c.getLinkState
        self.get_base_pose = c.getBasePositionAndOrientation
        self.get_base_velocity = c.getBaseVelocity
        self.set_joint_motor_control = c.setJointMotorControl2
        self.apply_settings()
        self.time = 0.0

    # ---- settings -----------------------------------------------------------------
    def apply_settings(self) -> None:
        """Time step, solver iterations, gravity along the tilted slope."""
        p = self.params
        c = self.client
        c.setPhysicsEngineParameter(
            fixedTimeStep=p.time_step,
            numSolverIterations=int(p.solver_iterations),
            numSubSteps=0,
            erp=p.contact_erp,
            contactERP=p.contact_erp,
            frictionERP=p.contact_erp,
            deterministicOverlappingPairs=1,
        )
        self.set_slope(p.slope_deg)

    def set_slope(self, slope_deg: float) -> None:
        """Tilt gravity so that the belt plane (z = 0) is a slope of ``slope_deg`` going
        down towards +x."""
        if not np.isfinite(slope_deg) or not -5.0 <= slope_deg <= 15.0:
            raise ValueError(f"slope_deg = {slope_deg!r} is outside its valid range [-5, 15] deg")
        self.slope_deg = float(slope_deg)
        a = np.radians(slope_deg)
        g = self.params.gravity
        self.gravity = np.array([g * np.sin(a), 0.0, -g * np.cos(a)])
        self.client.setGravity(*self.gravity)

    # ---- loading ------------------------------------------------------------------
    def load(self, name: str, text: str | None = None, fixed_base: bool = False) -> Body:
        """Load the generated file ``name`` (:func:`urdf_path`), or ``text`` when given."""
        c = self.client
        flags = c.URDF_USE_INERTIA_FROM_FILE | c.URDF_MAINTAIN_LINK_ORDER
        if text is None:
            uid = c.loadURDF(urdf_path(name), useFixedBase=fixed_base, flags=flags)
        else:
            fd, path = tempfile.mkstemp(suffix=".urdf", prefix="toe_env_")
            try:
                with os.fdopen(fd, "w") as fh:
                    fh.write(text)
                uid = c.loadURDF(path, useFixedBase=fixed_base, flags=flags)
            finally:
                os.unlink(path)
        if uid < 0:  # pragma: no cover - pybullet raises instead
            raise RuntimeError(f"could not load {name}")
        return Body(self, uid)

    # ---- stepping -----------------------------------------------------------------
    def step(self) -> None:
        self.step_simulation()
        self.time += self.params.time_step

    # ---- rendering ----------------------------------------------------------------
    def render(self, target, width: int = 320, height: int = 240, distance: float = 0.9,
               yaw: float = 50.0, pitch: float = -20.0) -> np.ndarray:
        """An RGB image (uint8, height x width x 3) from a camera looking at ``target``.

        The camera's "up" is against gravity, so the slope shows as a tilted belt.
        """
        c = self.client
        up = -self.gravity / np.linalg.norm(self.gravity)
        yaw_r, pitch_r = np.radians(yaw), np.radians(pitch)
        # Direction from target to eye, built in the frame whose z is "up".
        z = up
        x = np.array([1.0, 0.0, 0.0]) - up * up[0]
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        d = (np.cos(pitch_r) * (np.cos(yaw_r) * -x + np.sin(yaw_r) * -y) - np.sin(pitch_r) * z)
        eye = np.asarray(target, dtype=float) + distance * d
        view = c.computeViewMatrix(eye.tolist(), list(map(float, target)), up.tolist())
        proj = c.computeProjectionMatrixFOV(fov=45.0, aspect=width / height, nearVal=0.02, farVal=10.0)
        renderer = c.ER_BULLET_HARDWARE_OPENGL if self.gui else c.ER_TINY_RENDERER
        _, _, rgba, _, _ = c.getCameraImage(width, height, view, proj, renderer=renderer)
        img = np.reshape(np.asarray(rgba, dtype=np.uint8), (height, width, 4))
        return np.ascontiguousarray(img[:, :, :3])

    # ---- closing ------------------------------------------------------------------
    @property
    def client(self) -> BulletClient:
        """The live physics client; raises RuntimeError after :meth:`close`."""
        if self._client is None:
            raise RuntimeError("the simulator is closed")
        return self._client

    @property
    def connected(self) -> bool:
        return self._client is not None

    def close(self) -> None:
        """Disconnect the client; safe to call twice."""
        client, self._client = self._client, None
        if client is not None:
            try:
                if client._client >= 0:
                    client.disconnect()
            except pybullet.error:  # already gone (e.g. GUI window closed)
                pass

    def __del__(self):  # pragma: no cover - best effort at interpreter exit
        with contextlib.suppress(pybullet.error, AttributeError, TypeError):
            self.close()
