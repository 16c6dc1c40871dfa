"""The world's work between two physics calls, as numba kernels over the whole batch.

Every control chunk (`simulation.control_substeps` physics steps) the batch world moves each
servo's command toward its target at the servo's speed, and after the physics it checks each
simulation for a blow-up, adds the servos' work, runs the touch switches' hysteresis and
notes obstacle contact, and at a path sample records each torso's pose and checks for a
fall. Done as a dozen NumPy calls that was a fixed cost per chunk of tens of microseconds,
a tenth of the physics time at small batches (docs/benchmarks.md); here it is one call over
preallocated arrays on each side of the physics call.

The kernels are pure: every array they read or write is passed in, nothing is global, and
they do exactly the NumPy arithmetic they replace (tests/naive.py holds those NumPy
versions; tests/test_chunk_kernels.py checks them bit for bit), so an episode's numbers do
not depend on which is used. `check_chunk_arrays` is the plain-Python check of shapes and
types the world runs once, when it binds its arrays."""

from __future__ import annotations

import math

import numba
import numpy as np

#: numpy sums a row of up to this many elements in one pairwise block (its PW_BLOCKSIZE);
#: `_pairwise_row_sum` reproduces that order of additions, so the servos must fit in one
PAIRWISE_BLOCK = 128


@numba.njit(cache=True)
def slew_toward(ctrl, target, max_delta, ids):
    """Each simulation in `ids` moves its commands `ctrl` (B, U) toward `target` by at most
    `max_delta` (B, U) per servo, in place: `ctrl += clip(target - ctrl, -max_delta,
    max_delta)`."""
    for i in ids:
        for j in range(ctrl.shape[1]):
            step = target[i, j] - ctrl[i, j]
            limit = max_delta[i, j]
            if step > limit:
                step = limit
            elif step < -limit:
                step = -limit
            ctrl[i, j] += step


@numba.njit(cache=True)
def _pairwise_row_sum(values):
    """numpy's sum of one short row (its pairwise order of additions, for bit-equal sums)."""
    n = values.shape[0]
    if n < 8:
        total = 0.0
        for j in range(n):
            total += values[j]
        return total
    r0, r1, r2, r3 = values[0], values[1], values[2], values[3]
    r4, r5, r6, r7 = values[4], values[5], values[6], values[7]
    j = 8
    while j < n - n % 8:
        r0 += values[j]
        r1 += values[j + 1]
        r2 += values[j + 2]
        r3 += values[j + 3]
        r4 += values[j + 4]
        r5 += values[j + 5]
        r6 += values[j + 6]
        r7 += values[j + 7]
        j += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while j < n:
        total += values[j]
        j += 1
    return total


@numba.njit(cache=True)
def after_chunk(active, unstable, qpos, warning, instability_warnings, actuator_force,
                actuator_velocity, chunk_s, work_j, sensordata, touch_adr, touch_on_n,
                touch_off_n, touch, obstacle_adr, collided):
    """The checks and records after a chunk of physics, in place, in this order:

    1. a still-active simulation whose instability warnings rose, or whose qpos is not
       finite, is over: `unstable` set, `active` cleared;
    2. each still-active simulation adds its servos' power, sum |force x velocity|, times
       `chunk_s` to `work_j`;
    3. every simulation's touch switches (B, 6) update from the foot forces at `touch_adr`
       of `sensordata`: on above `touch_on_n`, off below `touch_off_n`, else unchanged;
    4. an active simulation with a positive obstacle-touch sensor (`obstacle_adr`) has
       `collided` set.

    Returns how many simulations step 1 stopped."""
    nsim, nu = actuator_force.shape
    stopped = 0
    power = np.empty(nu)
    for i in range(nsim):
        if active[i]:
            blown = False
            for w in instability_warnings:
                if warning[i, w, 1] > 0:
                    blown = True
            if not blown:
                for q in qpos[i]:
                    if not np.isfinite(q):
                        blown = True
                        break
            if blown:
                unstable[i] = True
                active[i] = False
                stopped += 1
        if active[i]:
            for j in range(nu):
                power[j] = abs(actuator_force[i, j] * actuator_velocity[i, j])
            work_j[i] += _pairwise_row_sum(power) * chunk_s
        for leg in range(touch_adr.shape[0]):
            force = sensordata[i, touch_adr[leg]]
            if force > touch_on_n[i, leg]:
                touch[i, leg] = True
            elif force < touch_off_n[i, leg]:
                touch[i, leg] = False
        if active[i]:
            for a in obstacle_adr:
                if sensordata[i, a] > 0:
                    collided[i] = True
                    break
    return stopped


@numba.njit(cache=True)
def _torso_pose(sensordata, i, position_adr, orientation_adr):
    """Simulation i's torso (x, y, z, yaw, tilt): position sensor, and yaw and tilt (the
    angle of its up axis from the vertical) from its orientation quaternion."""
    x = sensordata[i, position_adr]
    y = sensordata[i, position_adr + 1]
    z = sensordata[i, position_adr + 2]
    qw = sensordata[i, orientation_adr]
    qx = sensordata[i, orientation_adr + 1]
    qy = sensordata[i, orientation_adr + 2]
    qz = sensordata[i, orientation_adr + 3]
    yaw = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    up_z = 1 - 2 * (qx * qx + qy * qy)
    if up_z > 1.0:  # clipped as np.clip does: a nan stays nan
        up_z = 1.0
    elif up_z < -1.0:
        up_z = -1.0
    return x, y, z, yaw, math.acos(up_z)


@numba.njit(cache=True)
def torso_poses(sensordata, position_adr, orientation_adr, out):
    """`out` (B, 5): every simulation's torso pose, columns x, y, z (m), yaw, tilt (rad)."""
    for i in range(out.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4] = _torso_pose(
            sensordata, i, position_adr, orientation_adr)


@numba.njit(cache=True)
def sample_torso(sensordata, position_adr, orientation_adr, active, fall_tilt, path_row,
                 fell):
    """A path sample: `path_row` (B, 3) gets each torso's x, y and yaw; an active simulation
    whose torso tilts beyond `fall_tilt` has `fell` set."""
    for i in range(path_row.shape[0]):
        x, y, _z, yaw, tilt = _torso_pose(sensordata, i, position_adr, orientation_adr)
        path_row[i, 0] = x
        path_row[i, 1] = y
        path_row[i, 2] = yaw
        if active[i] and tilt > fall_tilt:
            fell[i] = True


@numba.njit(cache=True)
def after_chunk_sampled(active, unstable, qpos, warning, instability_warnings,
                        actuator_force, actuator_velocity, chunk_s, work_j, sensordata,
                        touch_adr, touch_on_n, touch_off_n, touch, obstacle_adr, collided,
                        position_adr, orientation_adr, fall_tilt, fell, path_row,
                        path_lengths):
    """`after_chunk`, then a path sample (`sample_torso` into `path_row`, and each episode
    still active counted in `path_lengths`): the work after a chunk that ends on a path
    sample, in one call. The Python between two physics calls runs on caches the physics
    has just filled with its own data, so each call there costs several times its warm
    price; one call instead of two is most of the saving. Returns `after_chunk`'s count."""
    stopped = after_chunk(active, unstable, qpos, warning, instability_warnings,
                          actuator_force, actuator_velocity, chunk_s, work_j, sensordata,
                          touch_adr, touch_on_n, touch_off_n, touch, obstacle_adr, collided)
    sample_torso(sensordata, position_adr, orientation_adr, active, fall_tilt, path_row, fell)
    for i in range(active.shape[0]):
        if active[i]:
            path_lengths[i] += 1
    return stopped


def check_chunk_arrays(nsim: int, nu: int, **arrays: np.ndarray) -> None:
    """Raise ValueError naming the array whose leading size is not the batch's, or whose
    servo count the kernels cannot sum exactly."""
    if nu > PAIRWISE_BLOCK:
        raise ValueError(f"{nu} servos: the chunk kernels sum at most {PAIRWISE_BLOCK} a row")
    for name, array in arrays.items():
        if not isinstance(array, np.ndarray) or array.shape[:1] != (nsim,):
            shape = getattr(array, "shape", type(array).__name__)
            raise ValueError(f"chunk kernels: {name} has shape {shape}; its first axis must "
                             f"be the batch's {nsim} simulations")
