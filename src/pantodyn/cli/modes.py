"""``pantodyn modes``: natural frequencies (and mode shapes) of a preset's catenary."""

from __future__ import annotations

import click

from pantodyn.cli._common import echo_json, output_dir, print_table


@click.command()
@click.option("--preset", default="en50318-2002", show_default=True, help="FE preset (en50318-2002, benchmark-2015).")
@click.option("--count", type=int, default=10, show_default=True, help="Number of modes.")
@click.option("--spans", "n_spans", type=int, help="Number of spans (default: the preset's).")
@click.option("--element-length", type=float, default=0.5, show_default=True, help="Largest element length [m].")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of the table.")
@click.option("--out", "out", type=click.Path(file_okay=False), help="Write the mode shapes (NetCDF) and JSON here.")
def modes(preset, count, n_spans, element_length, as_json, out):
    """Natural frequencies of the catenary with every dropper taut (shift-invert Lanczos)."""
    from pantodyn.catenary.modal import natural_modes
    from pantodyn.catenary.model import build_catenary
    from pantodyn.catenary.parameters import FESettings
    from pantodyn.catenary.preset import load_fe_preset
    from pantodyn.errors import ParameterError

    out_dir = output_dir(out)
    if count < 1:
        raise ParameterError(f"--count = {count!r}: out of range; allowed range [1, inf) [-]")
    settings = FESettings(element_length=element_length)
    fe_preset = load_fe_preset(preset, **({} if n_spans is None else {"n_spans": n_spans}))
    model = build_catenary(fe_preset.catenary, settings.element_length)
    result = natural_modes(model, count)
    data = {
        "preset": preset,
        "n_spans": model.layout.n_spans,
        "element_length_m": element_length,
        "n_dof": model.n_dof,
        "frequencies_hz": result.frequencies.tolist(),
    }
    if out_dir is not None:
        from pantodyn.io import write_json, write_netcdf

        write_netcdf(result.to_xarray(), out_dir / f"modes_{preset}.nc")
        write_json(data, out_dir / f"modes_{preset}.json")
    if as_json:
        echo_json(data)
        return
    print_table(f"Natural frequencies, {preset}, {model.layout.n_spans} spans ({model.n_dof} DOFs, droppers taut)",
                ["mode", "frequency"], [[str(i + 1), f"{f:.4f} Hz"] for i, f in enumerate(result.frequencies)])
    if out_dir is not None:
        click.echo(f"written: {out_dir / f'modes_{preset}.nc'}, {out_dir / f'modes_{preset}.json'}")
