"""Robot profiles: the thesis' figures and the fit model."""

from __future__ import annotations

import pytest

from rmr import profiles
from tests.codegen.support import compiled_ok


def test_every_robot_of_the_thesis_has_a_profile():
    assert set(profiles.names()) >= {"pibot", "kilobot", "epuck", "khepera4", "rone", "scarab"}
    for name in profiles.names():
        p = profiles.load(name)
        assert p.name == name and p.radius_m > 0 and p.max_speed_m_s > 0
        assert p.radio_range_m > 0 and p.radio_bandwidth_bit_s > 0 and p.control_rate_hz > 0
        assert p.program_bytes > 0 and p.vm_ram_bytes > 0 and p.fact_capacity > 0


def test_pibot_figures_from_the_thesis():
    p = profiles.load("pibot")
    assert p.ram_bytes == 8 * 1024 * 1024 // 8          # 8 Mbit SRAM
    assert p.flash_bytes == 512 * 1024 // 8             # 512 Kbit flash
    assert p.radius_m == 0.07 and p.control_rate_hz == 60
    assert p.radio_protocol == "IEEE 802.15.4"


@pytest.mark.parametrize("name, ram, flash, radius", [
    ("rone", 64 * 1024, 256 * 1024, 0.05),
    ("epuck", 8 * 1024, 144 * 1024, 0.0375),
    ("khepera4", 512 * 1024 * 1024, 512 * 1024 * 1024, 0.07),
    ("kilobot", 2048, 32 * 1024, 0.0165),
])
def test_table_2_1_figures(name, ram, flash, radius):
    p = profiles.load(name)
    assert (p.ram_bytes, p.flash_bytes, p.radius_m) == (ram, flash, radius)


def test_fit_grows_with_the_program_and_the_fact_store():
    small = compiled_ok("p(R, 1). p(R, N) -o q(R, N).")
    big = compiled_ok("".join(f"p{i}(R, {i}) -o p{i + 1}(R, {i}).\n" for i in range(50)))
    for name in ("kilobot", "pibot"):
        prof = profiles.load(name)
        a = profiles.fit(small.program, len(small.bytecode), prof)
        b = profiles.fit(big.program, len(big.bytecode), prof)
        assert a.bytecode_bytes < b.bytecode_bytes and a.vm_bytes <= b.vm_bytes
        assert prof.name in a.report()
    kilobot, pibot = profiles.load("kilobot"), profiles.load("pibot")
    assert profiles.vm_fixed_bytes(small.program, kilobot) < profiles.vm_fixed_bytes(small.program, pibot)


def test_bad_profiles_are_reported(tmp_path):
    with pytest.raises(profiles.ProfileError, match="known profiles"):
        profiles.load("nope")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'bad'\n[body]\n")
    with pytest.raises(profiles.ProfileError, match="invalid robot profile"):
        profiles.load(str(bad))
