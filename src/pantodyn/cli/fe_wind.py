"""``pantodyn fe-wind``: wind on the finite-element catenary and the ROM driven by the same wind.

Runs :func:`pantodyn.studies.fe_wind.fe_wind_study`: no wind, aerodynamic damping only, steady
wind, steady + turbulence (several seeds) on the FE model, and the ROM driven by the same wind
projected on its span mode. Wind speeds in m/s (as wind data quote them), train speed in km/h.
"""

from __future__ import annotations

import click

from pantodyn.cli._common import echo_json, kmh_to_ms, output_dir, print_table


@click.command("fe-wind")
@click.option("--preset", default="en50318-2002", show_default=True, help="FE preset (en50318-2002, benchmark-2015).")
@click.option("--speed", type=float, default=250.0, show_default=True, help="Train speed [km/h].")
@click.option("--spans", "n_spans", type=int, help="Number of spans (default: the preset's).")
@click.option("--mean-wind-speed", type=float, help="Mean wind speed normal to the wire [m/s] (default 20).")
@click.option("--turbulence-intensity", type=float, help="Turbulence intensity sigma_u / U [-] (default 0.21).")
@click.option("--lift-coefficient", type=float, help="Mean lift coefficient C_L [-] (default 0.3, study assumption).")
@click.option("--seed", type=int, default=0, show_default=True, help="First seed of the turbulence.")
@click.option("--realisations", type=int, default=3, show_default=True, help="Turbulent realisations (seeds seed, seed+1, ...).")
@click.option("--pre-roll", type=float, default=0.0, show_default=True,
              help="Time the pantograph runs before the first anchor while the wind acts [s].")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of the table.")
@click.option("--out", "out", type=click.Path(file_okay=False), help="Write NetCDF, PNG and JSON here.")
def fe_wind(preset, speed, n_spans, mean_wind_speed, turbulence_intensity, lift_coefficient, seed, realisations,
            pre_roll, as_json, out):
    """Wind on the FE model (mean + coherent turbulence + aerodynamic damping) vs the ROM, same wind."""
    from pantodyn.catenary import load_fe_preset
    from pantodyn.catenary.simulation import check_speed
    from pantodyn.errors import ParameterError
    from pantodyn.studies.fe_wind import fe_wind_study
    from pantodyn.studies.wind_study import study_wind

    out_dir = output_dir(out)
    speed_ms = kmh_to_ms(speed)
    overrides = {k: v for k, v in (("mean_wind_speed", mean_wind_speed), ("turbulence_intensity", turbulence_intensity),
                                   ("lift_coefficient", lift_coefficient)) if v is not None}
    wind = study_wind(**overrides)
    if seed < 0:
        raise ParameterError(f"--seed = {seed}: out of range; allowed range [0, inf) [-]")
    if not 1 <= realisations <= 100:
        raise ParameterError(f"--realisations = {realisations}: out of range; allowed range [1, 100] [-]")
    if not pre_roll >= 0:
        raise ParameterError(f"--pre-roll = {pre_roll!r}: out of range; allowed range [0, inf) [s]")
    pr = load_fe_preset(preset, **({} if n_spans is None else {"n_spans": n_spans}))
    check_speed(speed_ms, pr.catenary.contact_wire_wave_speed)

    def progress(i, n, label):
        if i < n:
            click.echo(f"pantodyn fe-wind: FE run {i + 1}/{n}: {label}", err=True)

    study = fe_wind_study(preset, speed, wind, seed=seed, realisations=realisations, n_spans=n_spans,
                          pre_roll=pre_roll, progress=None if as_json else progress)
    data = study.to_dict()
    stem = f"fe_wind_{preset}_{speed:g}kmh"
    if out_dir is not None:
        from pantodyn.io import write_figure, write_json

        study.to_netcdf(out_dir / f"{stem}.nc")
        write_figure(study.plot(), out_dir / f"{stem}.png")
        write_json(data, out_dir / f"{stem}.json")
    if as_json:
        echo_json(data)
        return
    click.echo(study.summary())
    rows = []
    changes = study.changes()
    for f, r, rl in zip(study.fe, study.rom, study.rom_long):
        fi, fs = f["indicators"], f["indicators_spread"]
        spread = f" +- {fs['contact_force_sd_N']:.2f}" if len(f["runs"]) > 1 else ""
        ch = changes["fe"].get(f["case"])
        chr_ = changes["rom_long"].get(f["case"])
        rows.append([
            f["case"], f"{fi['mean_contact_force_N']:.2f}", f"{fi['contact_force_sd_N']:.2f}{spread}",
            f"{fi['actual_max_N']:.1f}", f"{fi['actual_min_N']:.1f}", f"{1e3 * f['static_uplift_midspan_m']:.2f}",
            "-" if ch is None else f"{100 * (ch['sd_ratio'] - 1):+.2f}",
            f"{rl['indicators']['contact_force_sd_N']:.3f}", "-" if chr_ is None else f"{100 * (chr_['sd_ratio'] - 1):+.2f}",
        ])
    print_table(
        f"FE {preset} {speed:g} km/h (analysis window {study.window[0]:.2f}-{study.window[1]:.2f} s; forces [N], "
        f"uplift [mm], changes [%]) vs ROM ({study.settings['rom_preset']}, "
        f"{study.rom_long[0]['runs'][0]['duration_s']:.0f} s), same wind",
        ["case", "F_m", "sigma", "max", "min", "uplift", "d sigma", "ROM sigma", "ROM d sigma"], rows)
    if out_dir is not None:
        click.echo(f"written: {out_dir / (stem + '.nc')}, {out_dir / (stem + '.png')}, {out_dir / (stem + '.json')}")
