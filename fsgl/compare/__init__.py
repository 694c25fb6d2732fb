"""`fsgl compare`: samplers against a converged reference at equal M (the paper's Figure 1).

    result = compare(scene, ["brdf", "fs"], [Path("overcast.exr")], spp=32)
    write_figure(result, Path("out/compare.png"))   # renders and false-colour error images
    write_json(result, Path("out/compare.json"))    # metrics, seconds and settings
    print(format_table(result))
    curves = convergence(scene, ["brdf", "fs"], [Path("overcast.exr")], [8, 16, 32, 64],
                         references=result.references())
    plot_convergence(curves, Path("out/convergence.png"))

One module per part: results.py (what was measured), run.py (compare, convergence),
plots.py (the matplotlib figures), report.py (JSON, table, figure files), command.py
(the command line), extras.py (the optional dependencies). The metrics themselves
(relative MSE, FLIP) are fsgl.metrics'.
"""

from fsgl.compare.command import (DEFAULT_CONVERGENCE_SPP, DEFAULT_ENVIRONMENTS, DEFAULT_OUT_DIR,
                                  add_compare_parser, cmd_compare, parse_sampler_list)
from fsgl.compare.extras import check_extras
from fsgl.compare.report import format_table, plot_convergence, write_figure, write_json
from fsgl.compare.results import (REFERENCE, CompareSettings, ComparisonResult, ConvergenceResult, MapComparison,
                                  MapConvergence, Measurement, Metrics, SamplerResult)
from fsgl.compare.run import check_environments, check_samplers, compare, convergence, default_samplers, measure

__all__ = [
    "DEFAULT_CONVERGENCE_SPP", "DEFAULT_ENVIRONMENTS", "DEFAULT_OUT_DIR", "REFERENCE", "CompareSettings",
    "ComparisonResult", "ConvergenceResult", "MapComparison", "MapConvergence", "Measurement", "Metrics",
    "SamplerResult", "add_compare_parser", "check_environments", "check_extras", "check_samplers", "cmd_compare",
    "compare", "convergence", "default_samplers", "format_table", "measure", "parse_sampler_list",
    "plot_convergence", "write_figure", "write_json",
]
