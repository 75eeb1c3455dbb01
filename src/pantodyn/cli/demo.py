"""``pantodyn demo``: the one command that shows what pantodyn does, on embedded defaults."""

from __future__ import annotations

from pathlib import Path

import click

from pantodyn.cli._common import output_dir, print_table

#: Paper Table 2: stiffness loss [%] -> natural frequency omega_n [rad/s].
PAPER_TABLE2_OMEGA = {0: 28.28, 10: 26.83, 20: 25.30, 30: 23.66}


@click.command()
@click.option("--out", "out", default="pantodyn-demo", show_default=True, type=click.Path(file_okay=False),
              help="Folder for the demo's NetCDF, PNG and JSON files.")
def demo(out):
    """ROM run, Table 2 study, FE model vs EN 50318 and the reduction error (embedded defaults)."""
    from pantodyn.cli.rom import indicator_rows
    from pantodyn.io import write_json
    from pantodyn.rom import simulate, uncoupled_natural_frequency
    from pantodyn.rom.config import build_rom_inputs

    out_dir = output_dir(out) or Path("pantodyn-demo")
    params, scenario, base = build_rom_inputs("paper-baseline")

    click.echo("== 1. Paper Table 2: natural frequency omega_n = sqrt(k_c / m_c) (Eq. 11) ==")
    rows, table2 = [], []
    for loss, paper in PAPER_TABLE2_OMEGA.items():
        degraded = params.with_stiffness_loss(loss)
        omega = uncoupled_natural_frequency(degraded)
        rows.append([f"{loss}", f"{degraded.k_c:.0f}", f"{omega:.2f}", f"{paper:.2f}", f"{omega - paper:+.3f}"])
        table2.append({"stiffness_loss_percent": loss, "k_c_N_per_m": degraded.k_c,
                       "natural_frequency_rad_s": omega, "paper_natural_frequency_rad_s": paper})
    print_table("", ["stiffness loss %", "k_c N/m", "omega_n rad/s", "paper rad/s", "difference"], rows)

    click.echo(f"\n== 2. Reduced-order run, preset {base}: {scenario.speed * 3.6:.0f} km/h, "
               f"{scenario.duration:g} s, {scenario.contact_law} contact ==")
    result = simulate(params, scenario)
    click.echo(result.summary())
    print_table("", ["indicator", "value"], indicator_rows(result.indicators))
    nc, png, js = out_dir / "rom_paper_baseline.nc", out_dir / "rom_paper_baseline.png", out_dir / "demo.json"
    result.to_netcdf(nc)
    result.save_plot(png)
    write_json({"table2_natural_frequency": table2, "rom_paper_baseline": result.to_dict()}, js)
    click.echo(f"\nwritten to {out_dir}/: {nc.name}, {png.name}, {js.name}")

    click.echo("\n== 3. Table 2 study: every column computed with the ROM (pantodyn degradation) ==")
    from pantodyn.cli.degradation import print_study, write_outputs
    from pantodyn.studies.table2 import table2_study

    study = table2_study(preset=base)
    print_study(study)
    paths = write_outputs(study, out_dir)
    click.echo(f"\nwritten to {out_dir}/: " + ", ".join(p.name for p in paths))

    click.echo("\n== 4. Finite-element reference model against EN 50318:2002 "
               "(pantodyn fe --preset en50318-2002 --speed 250) ==")
    from pantodyn.catenary.simulation import run_preset
    from pantodyn.cli.fe import print_reference_table

    fe_result = run_preset("en50318-2002", 250.0)
    click.echo(fe_result.summary())
    print_reference_table(fe_result, "en50318-2002", 250.0)
    from pantodyn.io import write_figure

    stem = out_dir / "fe_en50318-2002_250kmh"
    fe_nc, fe_png, fe_js = (stem.with_suffix(ext) for ext in (".nc", ".png", ".json"))
    fe_result.to_netcdf(fe_nc)
    write_figure(fe_result.plot(), fe_png)
    write_json(fe_result.to_dict(), fe_js)
    click.echo(f"\nwritten to {out_dir}/: {fe_nc.name}, {fe_png.name}, {fe_js.name}")

    click.echo("\n== 5. Modal reduction of the FE model to the two-coordinate model: reduction error (Eq. 9), "
               "EN 50318 at 250 km/h (pantodyn reduce --preset en50318-2002 --speed 250) ==")
    from pantodyn.reduction import run_reduction

    study = run_reduction("en50318-2002", 250.0)
    click.echo(study.summary())
    paths = study.write(out_dir / "reduce")
    click.echo(f"\nwritten to {out_dir / 'reduce'}/: " + ", ".join(Path(p).name for p in paths or []))
