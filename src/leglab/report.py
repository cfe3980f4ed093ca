"""An HTML report of built-in experiments: one page, ``index.html``, with every experiment's
figures, its published-vs-leglab table, run times, provenance, links to the NetCDF files,
interactive maps and animations.  Self-contained: the images, animations and Plotly's
JavaScript (from the ``plotly`` package, written beside the page) lie in the same folder;
nothing is fetched from the network to view it.
"""

from __future__ import annotations

import html
import json
import math
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Section", "write_report", "experiment_section", "animations"]


@dataclass
class Section:
    """One experiment's part of the page (paths relative to the report's folder)."""

    title: str
    figure: str = ""
    description: str = ""
    summaries: list = field(default_factory=list)
    published: list = field(default_factory=list)  # (quantity, published, source, leglab)
    images: list = field(default_factory=list)
    netcdf: list = field(default_factory=list)
    maps: list = field(default_factory=list)  # (name, Dataset) drawn interactively
    provenance: dict = field(default_factory=dict)
    seconds: float = 0.0


def _measure(summaries, entry):
    """The leglab value of a published-table entry, from the run's summaries."""
    s = next((s for s in summaries if s.get("map") == entry["map"]), None)
    if s is None or entry["measure"] not in s:
        return "—"
    value = s[entry["measure"]]
    if isinstance(value, tuple):
        return f"{value[0]:.4g}–{value[1]:.4g} {value[2]}"
    if isinstance(value, list):  # bifurcations: (kind, value)
        kind = entry.get("kind")
        picked = [v for k, v in value if kind is None or k == kind]
        return ", ".join(f"{math.degrees(v):.3f}°" for v in picked) or "—"
    return f"{value:.4g} {entry.get('unit', '')}".strip()


def experiment_section(exp, summaries, out: Path, seconds: float, scale: float) -> Section:
    """The section of an experiment run into ``out/<exp.name>``."""
    from . import __version__

    folder = Path(out) / exp.name
    images = sorted(p.relative_to(out).as_posix() for p in folder.glob("*.png"))
    netcdf = sorted(p.relative_to(out).as_posix() for p in folder.glob("*.nc"))
    published = [(e["quantity"], e["published"], e.get("source", ""), _measure(summaries, e))
                 for e in getattr(exp, "published_table", [])]
    if exp.published.get("min_speed"):
        for k, v in exp.published["min_speed"].items():
            name = next((s["map"] for s in summaries if s["map"].endswith(f"preload{float(k)}")), None)
            leg = _measure(summaries, {"map": name, "measure": "min_stable_speed", "unit": "m/s"})
            published.append((f"minimal stable speed, preload {float(k):.0%}", f"{v} m/s",
                              exp.figure, leg))
    maps = []
    from .io import load

    for path in netcdf:
        ds = load(Path(out) / path)
        if ds.attrs.get("method") in ("steps_to_fall", "apex_map") and len(ds.dims) == 2:
            maps.append((Path(path).stem, ds))
            if len(maps) >= 2:
                break
    provenance = {"leglab": __version__, "python": platform.python_version(),
                  "resolution": f"{scale:g} × the published grid", "model": json.dumps(exp.model or exp.quadruped or exp.hopper)}
    return Section(exp.title, exp.figure, exp.description, summaries, published, images, netcdf,
                   maps, provenance, seconds)


def animations(out: Path) -> list[tuple[str, str]]:
    """One gait per leg design, animated into ``out/animations``: (title, relative path)."""
    from .animation import animate
    from .control import Terrain, studies
    from .control.hopper import run
    from .legs import Pantograph, Telescopic, TwoSegment
    from .runner import SpringMass
    from .trajectory import simulate

    folder = Path(out) / "animations"
    folder.mkdir(parents=True, exist_ok=True)
    panto = Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)
    runs = [
        ("SLIP (telescopic, 20 kN/m, 68°), its stable gait", "slip.gif",
         simulate(SpringMass(Telescopic(1.0, 20e3), 80.0, math.radians(68)), 0.9403, 5.1159, steps=3), 0.5),
        ("Cheetah pantograph (k10% 500 N/m, 65°): seed Fig. 2.14's gait", "cheetah.gif",
         simulate(SpringMass(panto, 0.5, math.radians(65)), 0.14729, 1.5809, steps=3), 0.25),
        ("Two-segment leg (knee 150°, k10% 500 N/m, 65°)", "two_segment.gif",
         simulate(SpringMass(TwoSegment.from_rest_length(0.16, math.radians(150), k10=500.0), 0.5,
                             math.radians(65)), 0.16, 1.5, steps=3), 0.25),
        ("The controlled hopper (seed ch. 3) over a 1.5 cm step down", "hopper.gif",
         run(studies.closest_seed_hopper().replace(terrain=Terrain.steps([0.6], [-0.015])),
             *studies.START, steps=5), 0.25),
    ]
    from .quadruped import scout_quadruped

    scout55 = scout_quadruped(angle=math.radians(55))
    runs.append(("Scout II's passively stable bound (55°): body and both legs", "scout_bound.gif",
                 simulate(scout55, 0.26981, 2.87696, steps=4, pitch=0.0, pitch_rate=-2.93684), 0.25))
    out_list = []
    for title, name, source, speed in runs:
        animate(source, folder / name, fps=20, speed=speed, dpi=60)
        out_list.append((f"{title} ({speed:g}× real time)", f"animations/{name}"))
    return out_list


_LABELS = {"angle_of_attack": ("α0 [deg]", 180 / math.pi), "stiffness": ("k [kN/m]", 1e-3),
           "speed": ("vx0 [m/s]", 1.0), "k10": ("k10% [N/m]", 1.0), "apex_height": ("y0 [m]", 1.0)}


def _heatmap(name, ds, div_id):
    """A Plotly heatmap of a 2-D map with hover: the cell's parameters and its value."""
    dims = list(ds.dims)
    x = "angle_of_attack" if "angle_of_attack" in dims else dims[0]
    y = next(d for d in dims if d != x)
    xl, xs = _LABELS.get(x, (x, 1.0))
    yl, ys = _LABELS.get(y, (y, 1.0))
    if "steps" in ds:
        z = ds["steps"].transpose(y, x).values.astype(float)
        what, colorscale = "steps", "Greys"
    else:
        z = np.where(ds["stable"].transpose(y, x).values == 1,
                     ds["multiplier"].transpose(y, x).values, np.nan)
        what, colorscale = "λ (stable cells)", "RdBu"
    trace = {"type": "heatmap", "x": (ds[x].values * xs).tolist(), "y": (ds[y].values * ys).tolist(),
             "z": [[None if not np.isfinite(v) else float(v) for v in row] for row in z],
             "colorscale": colorscale, "hovertemplate": f"{xl} = %{{x:.4g}}<br>{yl} = %{{y:.4g}}<br>"
             f"{what} = %{{z:.4g}}<extra></extra>"}
    layout = {"title": {"text": name, "font": {"size": 13}}, "width": 520, "height": 420,
              "xaxis": {"title": {"text": xl}}, "yaxis": {"title": {"text": yl}},
              "margin": {"l": 60, "r": 20, "t": 40, "b": 50}}
    return (f'<div id="{div_id}" class="map" data-what="{html.escape(what)}"></div>\n<script>'
            f'Plotly.newPlot("{div_id}", {json.dumps([trace])}, {json.dumps(layout)}, '
            '{"displaylogo": false, "responsive": false});</script>')


_STYLE = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
color:#222}h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:.8em 0;font-size:.9em}td,th{border:1px solid #ccc;
padding:.3em .6em;text-align:left;vertical-align:top}th{background:#f3f3f3}
.figs img{max-width:48%;margin:.3em;border:1px solid #eee}.anims img{max-width:48%;margin:.3em}
.maps{display:flex;flex-wrap:wrap;gap:1em}small{color:#666}code{background:#f6f6f6;padding:0 .2em}"""


def write_report(out, sections, anims=(), *, title="leglab: stability of compliant legs") -> Path:
    """Write ``out/index.html`` (and ``out/plotly.min.js``) from the sections; returns the
    page's path."""
    from plotly.offline import get_plotlyjs

    from . import __version__

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "plotly.min.js").write_text(get_plotlyjs(), encoding="utf-8")
    e = html.escape
    parts = [f"<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'><title>{e(title)}</title>"
             f"<style>{_STYLE}</style><script src='plotly.min.js'></script></head><body>",
             f"<h1>{e(title)}</h1><p>leglab {e(__version__)}, written "
             f"{time.strftime('%Y-%m-%d %H:%M')} — every number on this page was computed by this "
             "run. Maps: hover a cell for its parameters and value.</p>"]
    if anims:
        parts.append("<h2 id='animations'>Animations: one gait per leg design</h2><div class='anims'>")
        parts += [f"<figure style='display:inline-block;width:48%;margin:0'><img src='{e(p)}' "
                  f"alt='{e(t)}'><figcaption><small>{e(t)}</small></figcaption></figure>"
                  for t, p in anims]
        parts.append("</div>")
    n_map = 0
    for k, s in enumerate(sections):
        parts.append(f"<h2 id='s{k}'>{e(s.title)}</h2><p><b>{e(s.figure)}</b></p>"
                     f"<p>{e(s.description)}</p>")
        if s.published:
            parts.append("<table class='published'><tr><th>quantity</th><th>published</th>"
                         "<th>source</th><th>leglab (this run)</th></tr>")
            parts += [f"<tr><td>{e(q)}</td><td>{e(p)}</td><td>{e(src)}</td><td>{e(v)}</td></tr>"
                      for q, p, src, v in s.published]
            parts.append("</table>")
        parts.append("<table class='results'><tr><th>result</th><th>summary</th><th>time</th></tr>")
        for r in s.summaries:
            from .experiments import _format_summary

            parts.append(f"<tr><td>{e(r['map'])}</td><td>{e(_format_summary(r))}</td>"
                         f"<td>{r.get('seconds', 0.0):.2f} s</td></tr>")
        parts.append("</table>")
        if s.maps:
            parts.append("<div class='maps'>")
            for name, ds in s.maps:
                parts.append(_heatmap(name, ds, f"map{n_map}"))
                n_map += 1
            parts.append("</div>")
        if s.images:
            parts.append("<div class='figs'>" + "".join(
                f"<img src='{e(p)}' alt='{e(Path(p).stem)}'>" for p in s.images) + "</div>")
        prov = "; ".join(f"{k}: {v}" for k, v in s.provenance.items())
        links = ", ".join(f"<a href='{e(p)}'>{e(Path(p).name)}</a>" for p in s.netcdf)
        parts.append(f"<p><small>Run time {s.seconds:.1f} s. Provenance: {e(prov)}.</small></p>"
                     f"<p><small>NetCDF: {links}</small></p>")
    parts.append("</body></html>")
    page = out / "index.html"
    page.write_text("\n".join(parts), encoding="utf-8")
    return page
