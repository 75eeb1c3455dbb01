"""Wind and electrical-thermal options of ``pantodyn rom`` (added to the lead's command)."""

import json

import pytest

from pantodyn.cli import main

#: The lead's ``pantodyn rom --json`` contract (tests/test_cli_rom.py): must survive the new options.
ROM_JSON_KEYS = {
    "natural_frequency_rad_s", "coupled_frequencies_rad_s", "mean_contact_force_N", "contact_force_sd_N",
    "stat_max_N", "stat_min_N", "actual_max_N", "actual_min_N", "p_contact_loss", "p_contact_loss_gaussian",
    "r_contact", "contact_loss_percent", "parameters",
}

WIND = ["--mean-wind-speed", "20", "--lift-coefficient", "0.3"]


def run(capsys, *args):
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_wind_and_current_add_keys_only(capsys):
    code, out, _ = run(capsys, "rom", "--duration", "10", *WIND, "--current", "300", "--json")
    assert code == 0
    data = json.loads(out)
    assert ROM_JSON_KEYS <= set(data)
    wind, thermal = data["wind"], data["thermal"]
    assert wind["modal_mass_ratio"] == pytest.approx(1.5 / 40.5, rel=1e-9)  # m_c / (mu L / 2)
    # aerodynamic damping is on c_c of the run
    assert data["parameters"]["c_c"] == pytest.approx(1.697 + wind["aerodynamic_damping_N_s_m"], rel=1e-12)
    assert wind["seed"] == 0
    assert thermal["current_A"] == 300
    # Arrhenius: the wire runs above T_ref = 293.15 K, so AF > 1 and the accelerated R(100) is lower
    assert thermal["wire"]["conductor_temperature_K"] > 293.15 and thermal["acceleration_factor"] > 1
    assert thermal["reliability_100s_accelerated"] < thermal["reliability_100s"]
    # Jensen: R(F) is convex, so a fluctuating force dissipates at least the power at the mean force
    assert thermal["contact"]["mean_power_W"] >= thermal["contact"]["power_at_mean_force_W"]


def test_no_new_option_no_new_key(capsys):
    code, out, _ = run(capsys, "rom", "--duration", "8", "--json")
    data = json.loads(out)
    assert "wind" not in data and "thermal" not in data


def test_wind_is_seeded_by_seed(capsys):
    a = json.loads(run(capsys, "rom", "--duration", "8", *WIND, "--seed", "2", "--json")[1])
    b = json.loads(run(capsys, "rom", "--duration", "8", *WIND, "--seed", "2", "--json")[1])
    c = json.loads(run(capsys, "rom", "--duration", "8", *WIND, "--seed", "3", "--json")[1])
    assert a == b
    assert a["contact_force_sd_N"] != c["contact_force_sd_N"]


def test_table_shows_wind_and_thermal_rows(capsys):
    code, out, _ = run(capsys, "rom", "--duration", "8", *WIND, "--current", "200")
    assert code == 0
    assert "aerodynamic damping added to c_c" in out and "Arrhenius acceleration factor" in out


@pytest.mark.parametrize("args", [["--lift-coefficient", "0.3"], ["--turbulence-intensity", "0.1"],
                                  ["--mean-wind-speed", "20", "--wind-spectrum", "kaimall"],
                                  ["--mean-wind-speed", "-3"], ["--current", "-1"]])
def test_bad_wind_or_current_exit_2(capsys, tmp_path, args):
    code, _, err = run(capsys, "rom", "--duration", "8", *args, "--out", str(tmp_path / "o"))
    assert code == 2 and err.startswith("pantodyn: error:")
    assert not (tmp_path / "o").exists()
