"""Power stage (sitl/firmware/power.py): the precomputed cubic inverse equals the closed form
written out, and the force-torque mixer's reuse of equal inputs equals mixing afresh."""

from __future__ import annotations

import math

import pytest

from sitl.firmware.fpu import f2i32
from sitl.firmware.power import CubicInverse, PowerStage
from sitl.model import PROP_21_PLUS, PROP_LEGACY, ModelParams, PropCurve


def cardano(prop: PropCurve, force_n: float) -> float:
    """The closed form in one piece (the definition `CubicInverse` computes in parts)."""
    a, b, c, d = prop.c3, prop.c2, prop.c1, prop.c0 - force_n
    p = (3.0 * a * c - b * b) / (3.0 * a * a)
    q = (2.0 * b * b * b - 9.0 * a * b * c + 27.0 * a * a * d) / (27.0 * a * a * a)
    disc = q * q / 4.0 + p * p * p / 27.0
    if disc >= 0.0:
        sd = math.sqrt(disc)
        t = math.cbrt(-q / 2.0 + sd) + math.cbrt(-q / 2.0 - sd)
    else:
        r = math.sqrt(-p / 3.0)
        phi = math.acos(max(-1.0, min(1.0, 3.0 * q / (2.0 * p * r))))
        t = 2.0 * r * math.cos(phi / 3.0)
    return t - b / (3.0 * a)


# a made-up curve with three real roots near F = 0 (the acos branch)
THREE_ROOTS = PropCurve("test", 0.0, -0.3, 0.0, 0.1, 0.0, 0.12, 0.006)


@pytest.mark.parametrize("prop", [PROP_21_PLUS, PROP_LEGACY, THREE_ROOTS], ids=lambda p: p.name)
def test_cubic_inverse_is_the_closed_form_to_the_bit(prop):
    inv = CubicInverse(prop)
    forces = [cmd / 65535.0 * prop.thrust_max_n for cmd in range(0, 140000, 7)] + [-1.0, 0.0, 1e-12, 3.0]
    for f in forces:
        assert inv(f) == cardano(prop, f)


def test_force_torque_reuse_equals_a_fresh_mix():
    inputs = [(0.3, 1e-4, -2e-4, 1e-5)] * 3 + [
              (0.0, 0.0, 0.0, 0.0), (-0.0, -0.0, 0.0, -0.0), (0.0, 0.0, 0.0, 0.0),
              (math.nan, 0.0, 0.0, 0.0), (math.nan, 0.0, 0.0, 0.0), (math.inf, 0.0, 0.0, 0.0),
              (0.2, -math.inf, 0.0, 0.0), (1e12, 0.0, 0.0, 0.0), (0.3, 1e-4, -2e-4, 1e-5)]
    for release in ("2025.09", "2025.02"):
        model = ModelParams(firmware_release=release)
        kept = PowerStage(model)
        for i, args in enumerate(inputs):
            fresh = PowerStage(model)
            kept.mix_force_torque(*args)
            fresh.mix_force_torque(*args)
            assert kept.req == fresh.req, (release, i, args)
            if i == 4:
                kept.stop()  # another writer of the commands in between


def test_force_torque_commands_convert_like_the_fpu():
    stage = PowerStage(ModelParams())
    s = 65535.0 / stage.tmax
    for f in (0.0, 0.01, 0.1, 1e6, 1e9, math.inf):
        stage.mix_force_torque(4.0 * f, 0.0, 0.0, 0.0)
        assert stage.req == (f2i32(f * s),) * 4


def test_legacy_mix_and_output_truncate_like_int_for_any_number_type():
    """`math.trunc` on Python floats, int() otherwise (numpy's float32 has no ``__trunc__``)."""
    np = pytest.importorskip("numpy")
    for thrust, roll, pitch, yaw in ((38000.7, 1201, -3003, 404), (np.float32(38000.7), 1201, -3003, 404),
                                     (38000.7, 1201, -3003, np.float32(404.0)), (20.5, -7, 9, -1)):
        stage = PowerStage(ModelParams())
        stage.mix_legacy(thrust, roll, pitch, yaw)
        r, p = int(roll / 2.0), int(pitch / 2.0)
        assert stage.req == (int(thrust - r + p + yaw), int(thrust - r - p - yaw),
                             int(thrust + r - p + yaw), int(thrust + r + p - yaw))
        for vb in (4.2, np.float32(3.7)):
            stage.vbat_filtered = vb
            k = 65535.0 / vb
            expect = [0 if m < stage.tmin_cmd else int(stage._voltage(m) * k) for m in stage.req]
            hi = max(expect)
            if hi > 65535:
                expect = [m - (hi - 65535) for m in expect]
            assert stage.output() == tuple(max(m, stage.idle_thrust) for m in expect)
