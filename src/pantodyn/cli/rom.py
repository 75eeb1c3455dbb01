"""``pantodyn rom``: run the two-coordinate reduced-order model."""

from __future__ import annotations

import click

from pantodyn.cli._common import echo_json, kmh_to_ms, output_dir, print_table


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
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of the table.")
@click.option("--out", "out", type=click.Path(file_okay=False), help="Write NetCDF time history, PNG and JSON here.")
def rom(preset, config_path, speed, duration, time_step, contact, stiffness_loss, seed, as_json, out):
    """Run the two-coordinate reduced-order model (paper Eqs. 4-8)."""
    from pantodyn.rom import simulate
    from pantodyn.rom.config import build_rom_inputs, read_config

    out_dir = output_dir(out)
    config = read_config(config_path) if config_path else None
    scenario_overrides = {
        "speed": None if speed is None else kmh_to_ms(speed),
        "duration": duration,
        "time_step": time_step,
        "contact_law": contact,
        "seed": seed,
    }
    params, scenario, base = build_rom_inputs(preset, config, scenario_overrides=scenario_overrides)
    params = params.with_stiffness_loss(stiffness_loss)
    result = simulate(params, scenario)

    data = result.to_dict()
    data["parameters"].update({"preset": base, "stiffness_loss_percent": stiffness_loss})
    if out_dir is not None:
        from pantodyn.io import write_json

        result.to_netcdf(out_dir / "rom.nc")
        result.save_plot(out_dir / "rom_contact_force.png")
        write_json(data, out_dir / "rom.json")
    if as_json:
        echo_json(data)
        return
    click.echo(result.summary())
    print_table(
        f"Contact-force indicators, {base}, {scenario.speed * 3.6:.0f} km/h, {scenario.contact_law}, "
        f"stiffness loss {stiffness_loss:g} %",
        ["indicator", "value"],
        indicator_rows(result.indicators),
    )
    if out_dir is not None:
        click.echo(f"written: {out_dir / 'rom.nc'}, {out_dir / 'rom_contact_force.png'}, {out_dir / 'rom.json'}")
