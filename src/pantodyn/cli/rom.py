"""``pantodyn rom``: run the two-coordinate reduced-order model."""

from __future__ import annotations

import click

import math

from pantodyn.cli._common import _jsonable, echo_json, kmh_to_ms, output_dir, print_table
from pantodyn.errors import ParameterError

#: Wind options of ``pantodyn rom`` -> WindParameters field (all need --mean-wind-speed).
_WIND_OPTIONS = {
    "--turbulence-intensity": "turbulence_intensity",
    "--wind-spectrum": "spectrum",
    "--vertical-wind-spectrum": "vertical_spectrum",
    "--lift-coefficient": "lift_coefficient",
}


def wind_parameters(mean_wind_speed, turbulence_intensity, wind_spectrum, vertical_wind_spectrum, lift_coefficient):
    """WindParameters from the wind options (None without --mean-wind-speed), validated."""
    given = dict(zip(_WIND_OPTIONS, (turbulence_intensity, wind_spectrum, vertical_wind_spectrum, lift_coefficient)))
    if mean_wind_speed is None:
        extra = [name for name, value in given.items() if value is not None]
        if extra:
            raise ParameterError(f"{extra[0]}: needs --mean-wind-speed (the wind options describe that wind)")
        return None
    from pantodyn.wind import WindParameters

    fields = {_WIND_OPTIONS[name]: value for name, value in given.items() if value is not None}
    return WindParameters(mean_wind_speed=mean_wind_speed, **fields)


def wind_summary(coupling, result) -> dict:
    """The ``wind`` key of ``pantodyn rom --json``: mapping, applied Q_w statistics, seed."""
    keep = result.time >= result.scenario.analysis_start
    q = result.dataset["wind_force"].values[keep]
    return {**coupling.to_dict(), "seed": result.scenario.seed, "applied_force_mean_N": float(q.mean()),
            "applied_force_sd_N": float(q.std()), "static_deflection_m": coupling.mean_force / result.parameters.k_c}


def wind_rows(wind: dict) -> list[list[str]]:
    """Rows of the wind part of the indicator table."""
    return [
        ["wind U / I / C_L", f"{wind['mean_wind_speed_m_s']:g} m/s / {wind['turbulence_intensity']:g} / {wind['lift_coefficient']:g}"],
        ["wind on x_c: m_c / M (modal acceleration kept)", f"{wind['modal_mass_ratio']:.4g}"],
        ["mean Q_w on x_c, static deflection", f"{wind['mean_force_N']:.4g} N, {1e3 * wind['static_deflection_m']:.4g} mm"],
        ["SD of Q_w on x_c", f"{wind['applied_force_sd_N']:.4g} N"],
        ["aerodynamic damping added to c_c", f"{wind['aerodynamic_damping_N_s_m']:.4g} N s/m"],
    ]


def indicator_rows(ind) -> list[list[str]]:
    """Rows of the standard indicator table."""
    return [
        ["mean contact force F_m", f"{ind.mean_contact_force_N:.2f} N"],
        ["standard deviation sigma", f"{ind.contact_force_sd_N:.2f} N"],
        ["statistical max F_m + 3 sigma", f"{ind.stat_max_N:.2f} N"],
        ["statistical min F_m - 3 sigma", f"{ind.stat_min_N:.2f} N"],
        ["actual max", f"{ind.actual_max_N:.2f} N"],
        ["actual min", f"{ind.actual_min_N:.2f} N"],
        ["P(F_int <= 0), time fraction (Eq. 7)", f"{ind.p_contact_loss:.5f}"],
        ["P(F_int <= 0), Gaussian closed form", f"{ind.p_contact_loss_gaussian:.5f}"],
        ["R_contact = 1 - P (Eq. 8)", f"{ind.r_contact:.5f}"],
        ["time without contact", f"{ind.contact_loss_percent:.3f} %"],
        ["contact-loss events", f"{ind.n_contact_loss_events}"],
    ]


@click.command()
@click.option("--preset", default=None, help="Parameter preset (default paper-baseline; see `pantodyn presets`).")
@click.option("--config", "config_path", type=click.Path(dir_okay=False), help="Scenario TOML file ([rom], [scenario]).")
@click.option("--speed", type=float, help="Train speed [km/h].")
@click.option("--duration", type=float, help="Simulated time [s].")
@click.option("--dt", "time_step", type=float, help="Time step [s].")
@click.option("--contact", type=click.Choice(["bilateral", "unilateral"]), help="Contact law.")
@click.option("--stiffness-loss", type=float, default=0.0, show_default=True, help="Uniform stiffness loss [% of k_c].")
@click.option("--seed", type=int, help="Seed of the random inputs.")
@click.option("--mean-wind-speed", type=float,
              help="Add wind (Section 3.1): mean speed normal to the wire [m/s]; Q_w on x_c and aerodynamic damping on c_c.")
@click.option("--turbulence-intensity", type=float, help="Wind turbulence intensity sigma_u / U [-] (default 0.21).")
@click.option("--wind-spectrum", type=str,
              help="Along-wind spectrum: kaimal, von_karman, davenport (default kaimal; acts only with C_L != 0).")
@click.option("--vertical-wind-spectrum", type=str, help="Vertical spectrum: kaimal, von_karman, panofsky (default panofsky).")
@click.option("--lift-coefficient", type=float, help="Mean lift coefficient C_L of the wire [-] (default 0).")
@click.option("--current", type=float,
              help="Current [A]: contact Joule power, wire temperature (linerate), Arrhenius factor (Section 3.3).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of the table.")
@click.option("--out", "out", type=click.Path(file_okay=False), help="Write NetCDF time history, PNG and JSON here.")
def rom(preset, config_path, speed, duration, time_step, contact, stiffness_loss, seed, mean_wind_speed,
        turbulence_intensity, wind_spectrum, vertical_wind_spectrum, lift_coefficient, current, as_json, out):
    """Run the two-coordinate reduced-order model (paper Eqs. 4-8)."""
    from pantodyn.rom import simulate
    from pantodyn.rom.config import build_rom_inputs, read_config

    out_dir = output_dir(out)
    wind = wind_parameters(mean_wind_speed, turbulence_intensity, wind_spectrum, vertical_wind_spectrum, lift_coefficient)
    if current is not None and not (math.isfinite(current) and current >= 0):
        raise ParameterError(f"--current = {current!r}: out of range; allowed range [0, inf) [A]")
    config = read_config(config_path) if config_path else None
    scenario_overrides = {
        "speed": None if speed is None else kmh_to_ms(speed),
        "duration": duration,
        "time_step": time_step,
        "contact_law": contact,
        "seed": seed,
    }
    params, scenario, base = build_rom_inputs(preset, config, scenario_overrides=scenario_overrides)
    reference_stiffness = params.k_c
    params = params.with_stiffness_loss(stiffness_loss)
    coupling, wind_force = None, None
    if wind is not None:
        from pantodyn.studies.wind_coupling import rom_wind_coupling

        coupling = rom_wind_coupling(params, scenario.span_length, wind)
        params = coupling.with_damping(params)
        wind_force = coupling.wind_force(seed=scenario.seed)
    result = simulate(params, scenario, wind_force=wind_force)
    thermal = None
    if current is not None:
        from pantodyn.studies.electrothermal import electrothermal_assessment

        try:
            thermal = electrothermal_assessment(result.time, result.contact_force, current, stiffness=params.k_c,
                                                reference_stiffness=reference_stiffness,
                                                analysis_start=scenario.analysis_start)
        except ImportError as exc:
            raise click.ClickException(str(exc)) from None

    data = result.to_dict()
    data["parameters"].update({"preset": base, "stiffness_loss_percent": stiffness_loss})
    if coupling is not None:
        data["wind"] = wind_summary(coupling, result)
    if thermal is not None:
        data["thermal"] = thermal.to_dict()
    if out_dir is not None:
        from pantodyn.io import write_json

        result.to_netcdf(out_dir / "rom.nc")
        result.save_plot(out_dir / "rom_contact_force.png")
        write_json(_jsonable(data), out_dir / "rom.json")
    if as_json:
        echo_json(data)
        return
    click.echo(result.summary())
    rows = indicator_rows(result.indicators)
    if coupling is not None:
        rows += wind_rows(data["wind"])
    if thermal is not None:
        rows += thermal.rows()
    print_table(
        f"Contact-force indicators, {base}, {scenario.speed * 3.6:.0f} km/h, {scenario.contact_law}, "
        f"stiffness loss {stiffness_loss:g} %",
        ["indicator", "value"],
        rows,
    )
    if out_dir is not None:
        click.echo(f"written: {out_dir / 'rom.nc'}, {out_dir / 'rom_contact_force.png'}, {out_dir / 'rom.json'}")
