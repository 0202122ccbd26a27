"""Vehicle files: the shipped one loads; bad ones are refused naming the key."""
from __future__ import annotations

import pytest

from quadlib.config import ConfigError
from quadlib.vehicle import DEFAULT_VEHICLE, load_vehicle


def test_os4_loads_with_its_published_values():
    v = load_vehicle()
    assert (v.mass_kg, v.arm_length_m, v.Ix_kg_m2, v.Iz_kg_m2) == (0.65, 0.23, 7.5e-3, 1.3e-2)
    assert v.hover_rotor_speed_rad_s == pytest.approx((0.65 * 9.81 / (4 * 3.13e-5)) ** 0.5)


@pytest.mark.parametrize("edit, key, reason", [
    (("mass_kg: 0.65", ""), "mass_kg", "missing"),
    (("mass_kg: 0.65", "mass_kg: -0.65"), "mass_kg", "negative"),
    (("thrust_coeff_n_s2: 3.13e-5", "thrust_coeff_n_s2: .nan"), "thrust_coeff_n_s2", "finite"),
    (("Ix_kg_m2: 7.5e-3", "Ix_kg_m2: .inf"), "Ix_kg_m2", "finite"),
    (("mass_kg: 0.65", "mass_kg: heavy"), "mass_kg", "number"),
    (("mass_kg: 0.65", "mass_kg: 0.65\nmas_kg: 1"), "mas_kg", "unknown"),
    (("gravity_m_s2: 9.81", "gravity_m_s2: 9.81\ndisturbances:\n  wind_ned_m_s: [1, 2]"), "wind_ned_m_s", "3 numbers"),
    (("mass_kg: 0.65", "mass_kg: [0.65"), "line", ""),
])
def test_bad_vehicle_file_is_refused_with_one_line_naming_the_key(tmp_path, edit, key, reason):
    path = tmp_path / "v.yaml"
    path.write_text(DEFAULT_VEHICLE.read_text().replace(*edit))
    with pytest.raises(ConfigError) as err:
        load_vehicle(path)
    msg = str(err.value)
    assert "\n" not in msg and key in msg and reason in msg and str(path) in msg
