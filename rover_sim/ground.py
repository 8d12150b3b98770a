"""Deformable ground in the MuJoCo rover: the Wong-Reece wheel on soil, coupled into the simulation.

How the soil acts on the rover (a world built with `Environment.soil` set, `rover_sim.vehicle`):

- Each wheel is two bodies on the same axle line: the **hub** (hinge ``wheel_<w>``, driven by
  the velocity servo, carrying the motor's reflected inertia) and the **tread** (hinge
  ``tread_<w>`` relative to the hub, carrying the wheel's mass and its collider). MuJoCo's rigid
  contact holds the tread on the ground: it carries the load (the support), the lateral forces
  of skid-steer turning, and rolls the tread without sliding at the ground speed `v = r
  omega_tread`.
- **Slip** is the hub turning faster than the tread: `s = 1 - omega_tread / omega_hub =
  -u / omega_hub`, `u` the tread hinge's speed. The hinge transmits the soil's shear: the torque
  `T(s, W)` of the Wong-Reece wheel at that slip and the wheel's current load (`rover_sim.
  wheel_soil`). Each control period the curve is linearised at the current slip, `T ~ T_0 +
  T'(s - s_k)`: the slope goes into the hinge's viscous damping `T' / |omega_hub|` (integrated
  implicitly by MuJoCo's `implicitfast`, so a stiff soil stays stable) and the offset into
  `qfrc_applied` on the hinge. In steady driving the transmitted torque is exactly the soil's.
- **Motion resistance** (compaction and bulldozing of the rut, `R = T / r - DP`) is a Coulomb
  torque `R r` on a fixed tendon that measures the tread's rotation relative to the chassis
  (hub plus tread hinge), so it resists the wheel rolling over the ground, not the slip.
- **Combined slip.** The soil's shear stress opposes the resultant slip velocity of the tread
  over the ground (Wong 2008, ch. 7, skid steering): a wheel spinning at slip has little left to
  hold it sideways. Each tread's contact friction (the Coulomb ground friction of the
  `Environment`) is scaled each period by `|v_side| / |(v_side, r u)|`, `v_side` the wheel's
  sideways velocity (chassis lateral velocity plus yaw rate times the axle's offset) and `r u`
  its longitudinal slip velocity (regularised at rest), but never below 1.05 times the drawbar
  pull the contact transmits per unit load (MuJoCo's friction is isotropic: the tread must not
  slide along its rolling direction, where the slip hinge stands for the soil). Without it a
  skid-steer rover could not turn in place on loose soil: turning needs a thrust near the
  lateral friction, more than the drawbar pull left by the rut.
- The **load** `W` of each wheel is the normal force of its contacts with the terrain, read at
  the start of each control period (`mj_contactForce`); **sinkage** `z(W, s)` is reported from
  the same model. The rigid contact keeps the wheel on the surface: sinkage is computed, not a
  geometric rut (its effect on the rover's height, a few cm, is neglected).

So the motor's measured work is the soil's: `T omega_hub = T omega_tread + T omega_hub s`, the
work of traction plus the slip loss, with the resistance `R r omega_tread` inside the former;
stalls happen where the soil's traction runs out (the torque saturates near full slip).
The curves are tabulated once per world over loads and slips (`GroundTable`, one vectorised
`wheel_soil` call over the whole grid) and interpolated for the four wheels each period.
`GroundMeter` integrates the two added energy components per physics step from the recorded
states: slip loss `-tau_hinge u` and resistance `R r |omega_hub + u|`.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from .soil import Soil
from .wheel_soil import wheel_soil

_LOADS = 40  # table rows: loads from 0 to _LOAD_SPAN times the nominal wheel load
_LOAD_SPAN = 4.0
_SLIPS = np.concatenate([np.linspace(-0.6, -0.05, 12), np.linspace(-0.04, 0.3, 35), np.linspace(0.32, 0.99, 24)])
_OMEGA_FLOOR = 0.3  # rad/s: hub speed below which slip is measured against this speed (standstill)
_MIN_SLOPE = 1e-3  # N m per unit slip: the hinge never goes limp
_GRIP_EPS = 0.02  # m/s: regularises the combined-slip direction at rest
_HOLD = 1.05  # the tread's contact always holds this multiple of the drawbar pull it transmits


@dataclass(frozen=True, kw_only=True, eq=False)
class GroundTable:
    """Wong-Reece resultants of one wheel on one soil, on a grid of loads and slips.

    Args:
        soil: the soil.
        radius_m: wheel radius, metres.
        width_m: wheel width, metres.
        loads_N: `(L,)` increasing loads, N.
        slips: `(S,)` increasing slips.
        torque_Nm: `(L, S)` drive torque.
        slope_Nm: `(L, S)` its derivative with slip.
        resistance_N: `(L, S)` motion resistance.
        sinkage_m: `(L, S)` sinkage.
    """

    soil: Soil
    radius_m: float
    width_m: float
    loads_N: np.ndarray
    slips: np.ndarray
    torque_Nm: np.ndarray
    slope_Nm: np.ndarray
    resistance_N: np.ndarray
    sinkage_m: np.ndarray

    @classmethod
    def build(cls, soil: Soil, radius_m: float, width_m: float, nominal_load_N: float) -> GroundTable:
        """Tabulate the curves for loads up to `_LOAD_SPAN` times `nominal_load_N` (one batch)."""
        loads = nominal_load_N * _LOAD_SPAN * np.linspace(0.0, 1.0, _LOADS) ** 1.5
        loads[0] = 1e-3 * nominal_load_N
        result = wheel_soil(soil, radius_m, width_m, loads[:, None], _SLIPS[None, :])
        torque = result.torque_Nm
        slope = np.maximum(np.gradient(torque, _SLIPS, axis=1), _MIN_SLOPE)
        return cls(soil=soil, radius_m=radius_m, width_m=width_m, loads_N=loads, slips=_SLIPS.copy(),
                   torque_Nm=torque, slope_Nm=slope, resistance_N=np.maximum(result.resistance_N, 0.0),
                   sinkage_m=result.sinkage_m)

    def __post_init__(self) -> None:
        stacked = np.stack([self.torque_Nm, self.slope_Nm, self.resistance_N, self.sinkage_m], axis=-1)
        object.__setattr__(self, "_stacked", stacked)

    def lookup(self, load_N: np.ndarray, slip: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Bilinear `(torque, slope, resistance, sinkage)` at `(k,)` loads and slips (clamped to the grid)."""
        li, lf = _cell(self.loads_N, load_N)
        si, sf = _cell(self.slips, slip)
        table: np.ndarray = self._stacked  # type: ignore[attr-defined]
        lf, sf = lf[:, None], sf[:, None]
        low = table[li, si] * (1 - sf) + table[li, si + 1] * sf
        high = table[li + 1, si] * (1 - sf) + table[li + 1, si + 1] * sf
        out = low * (1 - lf) + high * lf
        return out[:, 0], out[:, 1], out[:, 2], out[:, 3]


def _as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """`indices` as the equal slice where they are evenly increasing, else themselves."""
    values = [int(i) for i in np.asarray(indices).ravel()]
    if len(values) < 2:
        return np.asarray(indices)
    step = values[1] - values[0]
    if step <= 0 or any(b - a != step for a, b in zip(values, values[1:])):
        return np.asarray(indices)
    return slice(values[0], values[-1] + 1, step)


def _cell(grid: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower cell indices and fractions of `values` on the increasing `grid`, clamped (np.clip
    costs several times more than minimum/maximum on four values)."""
    v = np.minimum(np.maximum(values, grid[0]), grid[-1])
    i = np.minimum(np.searchsorted(grid, v, side="right") - 1, len(grid) - 2)
    return i, (v - grid[i]) / (grid[i + 1] - grid[i])


@dataclass(frozen=True, kw_only=True, eq=False)
class GroundReport:
    """What the ground did during a leg.

    Args:
        slip_mean: mean wheel slip over the control periods the rover drove straight, or NaN.
        slip_max: largest such slip, or NaN.
        sinkage_max_m: largest wheel sinkage, metres (0 on rigid ground).
        slip_loss_J: mechanical energy dissipated by slip, joules (0 on rigid ground).
        resistance_J: mechanical energy of compaction and bulldozing, joules (0 on rigid ground).
    """

    slip_mean: float = float("nan")
    slip_max: float = float("nan")
    sinkage_max_m: float = 0.0
    slip_loss_J: float = 0.0
    resistance_J: float = 0.0

    def as_columns(self) -> dict[str, float]:
        """The stored leg columns (``leg_slip_mean`` ...)."""
        return {"leg_slip_mean": self.slip_mean, "leg_slip_max": self.slip_max,
                "leg_sinkage_max_m": self.sinkage_max_m, "leg_slip_loss_J": self.slip_loss_J,
                "leg_resistance_J": self.resistance_J}


@dataclass(frozen=True, kw_only=True, eq=False)
class SoilBlend:
    """A soil map in a compiled world (`rover_sim.soil_map`): the soft weight on the heightfield's
    grid and the wheel curves at `rover_sim.soil_map.LEVELS` weights.

    Args:
        tables: the `GroundTable` of each level, firm (weight 0) to soft (weight 1), on the same
            loads and slips.
        weights: `(ny, nx)` soft weights on the heightfield grid.
        origin_m: `(x, y)` of grid point `[0, 0]`, metres.
        cell_m: grid spacing, metres.
    """

    tables: tuple[GroundTable, ...]
    weights: np.ndarray
    origin_m: tuple[float, float]
    cell_m: float

    def __post_init__(self) -> None:
        rows = [np.stack([t.torque_Nm, t.slope_Nm, t.resistance_N, t.sinkage_m], axis=-1).tolist() for t in self.tables]
        object.__setattr__(self, "_rows", rows)

    @property
    def rows(self) -> list[list[list[list[float]]]]:
        """Each level's `(loads, slips, 4)` curves as nested lists (as `SoilGround` reads its table)."""
        return self._rows  # type: ignore[attr-defined]

    def weights_at(self, xyz_m: np.ndarray) -> list[float]:
        """Bilinear soft weights at `(k, >=2)` world points (clamped to the grid)."""
        ny, nx = self.weights.shape
        out = []
        for x, y in np.asarray(xyz_m)[:, :2].tolist():
            u = min(max((x - self.origin_m[0]) / self.cell_m, 0.0), nx - 1.0)
            v = min(max((y - self.origin_m[1]) / self.cell_m, 0.0), ny - 1.0)
            j, i = min(int(u), nx - 2), min(int(v), ny - 2)
            fu, fv = u - j, v - i
            w = self.weights
            out.append(float((w[i, j] * (1 - fu) + w[i, j + 1] * fu) * (1 - fv) + (w[i + 1, j] * (1 - fu) + w[i + 1, j + 1] * fu) * fv))
        return out


class SoilGround:
    """The soil's coupling into one compiled world (see module docstring).

    Args:
        model: the compiled model (its tread hinges and rolling tendons are written each period).
        table: the wheel's curves.
        hub_dofs: `(4,)` dof addresses of the hub hinges (`WHEELS` order).
        tread_dofs: `(4,)` dof addresses of the tread hinges.
        tendons: `(4,)` ids of the rolling tendons.
        tread_geoms: `(4,)` collider geom ids of the treads.
    """

    def __init__(self, model: mujoco.MjModel, table: GroundTable, hub_dofs: np.ndarray, tread_dofs: np.ndarray,
                 tendons: np.ndarray, tread_geoms: np.ndarray, *, root_dof: int, root_qpos: int,
                 wheel_x_m: np.ndarray, drives: slice, blend: SoilBlend | None = None) -> None:
        self.table = table
        self.blend = blend
        self.drives = drives
        self.tread_geoms = tread_geoms
        self._mu = float(model.geom_friction[tread_geoms[0], 0])
        self._root = (root_dof, root_qpos)
        self._wheel_x = wheel_x_m.tolist()
        self.hub_dofs, self.tread_dofs, self.tendons = hub_dofs, tread_dofs, tendons
        self._wheel_of = np.full(model.ngeom, -1, dtype=np.intp)
        self._wheel_of[tread_geoms] = np.arange(4)
        self._wheel_list: list[int] = self._wheel_of.tolist()
        self._dof_pairs = list(zip(hub_dofs.tolist(), tread_dofs.tolist()))
        self._loads, self._slips = table.loads_N.tolist(), table.slips.tolist()
        self._rows = np.stack([table.torque_Nm, table.slope_Nm, table.resistance_N, table.sinkage_m], axis=-1).tolist()
        self._slip_range = (self._slips[0], self._slips[-1])
        self._load_range = (self._loads[0], self._loads[-1])
        self._last_cells = (len(self._loads) - 2, len(self._slips) - 2)  # the highest lower-cell indices
        self.last_slip: list[float] = [0.0] * 4  # each wheel's slip at the last update
        self.last_sinkage: list[float] = [0.0] * 4  # and its sinkage, metres
        self._settings = np.zeros((3, 4))  # offsets, damping, resistance torques
        # The same addresses as slices where they are evenly spaced (the vehicle's order: hub and
        # tread alternate): slice assignment costs a fraction of fancy indexing on four values.
        self._tread_at, self._tendon_at, self._geom_at = (_as_slice(a) for a in (tread_dofs, tendons, tread_geoms))

    def loads(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """`(4,)` normal contact force on each tread, N (elliptic cones: a contact's first
        constraint row is its normal force)."""
        return np.array(self._loads_of(data))

    def _loads_of(self, data: mujoco.MjData) -> list[float]:
        """`loads` as plain floats: each tread's contact forces summed in contact order (a handful
        of contacts: a Python loop costs a third of the array route's per-call overhead)."""
        out = [0.0, 0.0, 0.0, 0.0]
        if data.ncon == 0:
            return out
        contacts = data.contact
        wheel_of, force = self._wheel_list, data.efc_force
        for (g1, g2), address in zip(contacts.geom.tolist(), contacts.efc_address.tolist()):
            wheel = max(wheel_of[g1], wheel_of[g2])  # the tread in the contact, or -1
            if wheel >= 0 and address >= 0:
                out[wheel] += float(force[address])
        return out

    def update(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Set the slip hinges and rolling tendons from the current state and the period's wheel
        speed commands (start of a control period).

        Four wheels in plain floats: at this size Python arithmetic costs a fraction of numpy's
        per-call overhead (this runs once per control period; `rover_sim.ground_batch.soil_settings`
        is the same evaluation over a leading axis of legs, bit for bit). The clamps are written
        out as the comparisons Python's `min` and `max` make (`max(a, b)` is `b if b > a else a`,
        `min(a, b)` is `b if b < a else a`), which gives the same values, NaN included, without a
        call per clamp.
        """
        qvel, command, loads, qw, qz = self.read(model, data)
        blend = self.blend
        soft = None if blend is None else blend.weights_at(data.geom_xpos[self.tread_geoms])
        dof = self._root[0]
        yaw = 2.0 * math.atan2(qz, qw)  # heading of a chassis that is near level
        lateral = -math.sin(yaw) * qvel[dof] + math.cos(yaw) * qvel[dof + 1]
        yaw_rate = qvel[dof + 5]
        lo_slip, hi_slip = self._slip_range
        radius, mu, wheel_x = self.table.radius_m, self._mu, self._wheel_x
        grid_loads, grid_slips, rows = self._loads, self._slips, self._rows
        (lo_load, hi_load), (last_load, last_slip) = self._load_range, self._last_cells
        floor, hypot = _OMEGA_FLOOR, math.hypot
        damping, offset, resistance_Nm, friction = [0.0] * 4, [0.0] * 4, [0.0] * 4, [0.0] * 4
        slips, sinkages = [0.0] * 4, [0.0] * 4
        for i, (hub, tread) in enumerate(self._dof_pairs):
            omega, u = qvel[hub], qvel[tread]
            speed = abs(omega)
            speed = floor if floor > speed else speed
            # The hub follows its servo within milliseconds: over the period it turns the way it is
            # commanded, so the offset takes that direction (the hub's own at its start would push
            # the wrong way for a whole period when it reverses).
            direction = command[i] / floor
            direction = direction if direction < 1.0 else 1.0
            direction = direction if direction > -1.0 else -1.0
            slip = -u / speed if omega >= 0 else u / speed
            slip = slip if slip < hi_slip else hi_slip
            slip = slip if slip > lo_slip else lo_slip
            load = loads[i]
            if soft is None:
                at = load if load < hi_load else hi_load
                at = at if at > lo_load else lo_load
                li = bisect_right(grid_loads, at) - 1
                li = li if li < last_load else last_load
                si = bisect_right(grid_slips, slip) - 1
                si = si if si < last_slip else last_slip
                lf = (at - grid_loads[li]) / (grid_loads[li + 1] - grid_loads[li])
                sf = (slip - grid_slips[si]) / (grid_slips[si + 1] - grid_slips[si])
                a, b, c, d = rows[li][si], rows[li][si + 1], rows[li + 1][si], rows[li + 1][si + 1]
                w00, w01, w10, w11 = (1 - lf) * (1 - sf), (1 - lf) * sf, lf * (1 - sf), lf * sf
                torque = w00 * a[0] + w01 * b[0] + w10 * c[0] + w11 * d[0]
                slope = w00 * a[1] + w01 * b[1] + w10 * c[1] + w11 * d[1]
                resistance = w00 * a[2] + w01 * b[2] + w10 * c[2] + w11 * d[2]
                sinkage = w00 * a[3] + w01 * b[3] + w10 * c[3] + w11 * d[3]
            else:
                torque, slope, resistance, sinkage = self._blended(soft[i], load, slip)
            side = abs(lateral + yaw_rate * wheel_x[i])
            sliding = abs(u) * radius
            combined = mu * (side + _GRIP_EPS) / (hypot(side, sliding) + _GRIP_EPS)
            carried = load if load > 1.0 else 1.0
            pull = _HOLD * (abs(torque / radius - resistance) / carried)  # what the contact must carry
            held = pull if pull > combined else combined
            friction[i] = held if held < mu else mu
            damping[i] = slope / speed
            offset[i] = (torque - slope * slip) * direction
            resistance_Nm[i] = resistance * radius
            slips[i] = slip
            sinkages[i] = sinkage
        self.write(model, data, damping, offset, resistance_Nm, friction)
        self.last_slip, self.last_sinkage = slips, sinkages

    def read(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple[list[float], list[float], list[float], float, float]:
        """What `update` evaluates from a state: `(qvel, wheel speed commands, (4,) tread loads,
        q_w, q_z of the chassis quaternion)`, as plain floats."""
        at = self._root[1]
        return (data.qvel.tolist(), data.ctrl[self.drives].tolist(), self._loads_of(data),
                float(data.qpos[at + 3]), float(data.qpos[at + 6]))

    def write(self, model: mujoco.MjModel, data: mujoco.MjData, damping: Sequence[float] | np.ndarray,
              offset: Sequence[float] | np.ndarray, resistance_Nm: Sequence[float] | np.ndarray,
              friction: Sequence[float] | np.ndarray) -> None:
        """Set one period's `(4,)` slip-hinge damping and offsets, rolling-tendon torques and
        tread friction in `model` and `data` (what `update` evaluated, or one leg's row of
        `rover_sim.ground_batch.soil_settings`)."""
        model.dof_damping[self._tread_at] = damping
        data.qfrc_applied[self._tread_at] = offset
        model.tendon_frictionloss[self._tendon_at] = resistance_Nm
        model.geom_friction[self._geom_at, 0] = friction
        self._settings = np.array([offset, damping, resistance_Nm], dtype=float)

    def _blended(self, soft: float, load: float, slip: float) -> list[float]:
        """`_interpolate` on a soil map: linear between the two tabulated soils nearest the soft weight."""
        assert self.blend is not None
        levels = len(self.blend.rows) - 1
        k = min(int(soft * levels), levels - 1)
        f = soft * levels - k
        low = self._interpolate(load, slip, self.blend.rows[k])
        high = self._interpolate(load, slip, self.blend.rows[k + 1])
        return [(1 - f) * a + f * b for a, b in zip(low, high)]

    def _interpolate(self, load: float, slip: float, table: list[list[list[float]]] | None = None) -> list[float]:
        """Bilinear `[torque, slope, resistance, sinkage]` of one wheel (load and slip on the grid)."""
        loads, slips, rows = self._loads, self._slips, self._rows if table is None else table
        (lo_load, hi_load), (last_load, last_slip) = self._load_range, self._last_cells
        load = max(lo_load, min(hi_load, load))
        li = min(bisect_right(loads, load) - 1, last_load)
        si = min(bisect_right(slips, slip) - 1, last_slip)
        lf = (load - loads[li]) / (loads[li + 1] - loads[li])
        sf = (slip - slips[si]) / (slips[si + 1] - slips[si])
        a, b, c, d = rows[li][si], rows[li][si + 1], rows[li + 1][si], rows[li + 1][si + 1]
        w00, w01, w10, w11 = (1 - lf) * (1 - sf), (1 - lf) * sf, lf * (1 - sf), lf * sf
        return [w00 * a[0] + w01 * b[0] + w10 * c[0] + w11 * d[0], w00 * a[1] + w01 * b[1] + w10 * c[1] + w11 * d[1],
                w00 * a[2] + w01 * b[2] + w10 * c[2] + w11 * d[2], w00 * a[3] + w01 * b[3] + w10 * c[3] + w11 * d[3]]

    def power(self, model: mujoco.MjModel, omega: np.ndarray, u: np.ndarray) -> tuple[float, float]:
        """Summed `(slip loss, resistance)` work of `(k, 4)` hub and tread speeds at the current
        settings, divided by the timestep (J / dt)."""
        offset, damping, resistance_Nm = self._settings
        slip_loss = ((damping * u - offset) * u).sum()
        resistance = (resistance_Nm * np.abs(omega + u)).sum()
        return float(slip_loss), float(resistance)

    @property
    def offset(self) -> np.ndarray:
        """`(4,)` torque offsets on the slip hinges this period, N m."""
        return self._settings[0]

    @property
    def damping(self) -> np.ndarray:
        """`(4,)` slip-hinge damping this period, N m s."""
        return self._settings[1]

    @property
    def resistance_Nm(self) -> np.ndarray:
        """`(4,)` rolling-resistance torques this period, N m."""
        return self._settings[2]


__all__ = ["GroundReport", "GroundTable", "SoilBlend", "SoilGround"]
