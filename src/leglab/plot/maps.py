"""Stability-map and Poincaré-map figures in the seed's style (Figs. 2.6, 2.9, 2.13)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

# how each swept parameter is shown: label, scale from SI
_DISPLAY = {
    "angle_of_attack": ("alpha [deg]", 180 / np.pi),
    "stiffness": ("k [kN/m]", 1e-3),
    "spring_stiffness": ("c_spring [kN/m]", 1e-3),
    "k10": ("k10% [N/m]", 1.0),
    "speed": ("vx [m/s]", 1.0),
    "energy": ("E [J]", 1.0),
    "apex_height": ("y0 [m]", 1.0),
    "mass": ("m [kg]", 1.0),
    "nu2": ("ν2", 1.0),
    "d14": ("d14", 1.0),
    "preload": ("d_pre [%]", 100.0),
    "touchdown_length": ("L_td [m]", 1.0),
    "liftoff_length": ("L_lo [m]", 1.0),
    "rest_length": ("L0 [m]", 1.0),
    "damping": ("d [N·s/m]", 1.0),
    "retraction_speed": ("ω_R [deg/s]", 180 / np.pi),
    "rotational_stiffness": ("k_rot [N·m/rad]", 1.0),
    "rotational_damping": ("d_rot [N·m·s/rad]", 1.0),
    "swing_fraction": ("swing fraction", 1.0),
    "retraction": ("L_ret [m]", 1.0),
    "leg_mass": ("m_leg [kg]", 1.0),
    "kp": ("Kp [m/J]", 1.0),
    "ki": ("Ki [m/J]", 1.0),
    "kd": ("Kd [m/J]", 1.0),
    "setpoint": ("E_set [J]", 1.0),
}

#: a hopper map's variable shown by each method, its label, scale and colour map
_HOPPER_SHOWN = {"steps_to_fall": ("steps", "steps", 1.0, "gray_r"),
                 "energy_drift": ("energy_drift", "energy drift [mJ]", 1e3, "RdBu_r"),
                 "step_study": ("passed", "step study passed (1: yes)", 1.0, "gray_r"),
                 "largest_step": ("step_down", "largest step down [cm]", 100.0, "viridis"),
                 "minimal_speed": ("minimal_speed", "slowest start speed [m/s]", 1.0, "viridis_r")}


def _axes_of(ds):
    dims = list(ds.dims)
    if len(dims) != 2:
        raise ValueError(f"a map figure needs a 2-D result; this one has dims {dims} "
                         "(select a slice with ds.isel(...))")
    x = "angle_of_attack" if "angle_of_attack" in dims else dims[0]
    y = next(d for d in dims if d != x)
    return x, y


def _grid(ds, name):
    label, scale = _DISPLAY.get(name, (name, 1.0))
    return ds[name].values * scale, label


def _title(ds, ax, title):
    if title is None:
        bits = [f"{k[6:]}={v:g}" for k, v in ds.attrs.items()
                if k.startswith("fixed_") and k[6:] in ("speed", "nu2", "d14", "preload", "mass")]
        title = " ".join(bits)
    ax.set_title(title, fontsize="small")


def _line(ds, values, ylabel, ax, title):
    """1-D sweeps: the quantity against the swept parameter."""
    (name,) = ds.dims
    x, xl = _grid(ds, name)
    ax.step(x, values, where="mid", color="k")
    ax.set_xlabel(xl)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    _title(ds, ax, title)
    return ax


def steps_map(ds, ax=None, title=None, colorbar=True):
    """Steps-to-fall map in grayscale, 0 (white) to max_steps (black), with colorbar
    (seed Fig. 2.9); a 1-D sweep gives steps against the parameter.  Returns the axes."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4))
    if len(ds.dims) == 1:
        return _line(ds, ds["steps"].values, "steps", ax, title)
    xname, yname = _axes_of(ds)
    x, xl = _grid(ds, xname)
    y, yl = _grid(ds, yname)
    steps = ds["steps"].transpose(yname, xname).values.astype(float)
    steps[steps < 0] = np.nan
    cap = int(ds.attrs.get("option_max_steps", np.nanmax(steps)))
    mesh = ax.pcolormesh(x, y, steps, cmap="gray_r", vmin=0, vmax=cap, shading="nearest")
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax, label="steps")
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    _title(ds, ax, title)
    return ax


def stable_region(ds, reference=None, ax=None, title=None):
    """Apex-map stable region in black over an optional reference region in grey
    (seed Fig. 2.13: pantograph in black, SLIP in grey).  Returns the axes."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4))
    if len(ds.dims) == 1:
        return _line(ds, ds["stable"].values, "stable fixed point (1: yes)", ax, title)
    xname, yname = _axes_of(ds)
    x, xl = _grid(ds, xname)
    y, yl = _grid(ds, yname)

    def mask(d):
        if "stable" in d:
            return (d["stable"].transpose(yname, xname).values == 1)
        return d["steps"].transpose(yname, xname).values >= int(d.attrs["option_max_steps"])

    from matplotlib.colors import ListedColormap

    if reference is not None:
        rx, _ = _grid(reference, xname)
        ry, _ = _grid(reference, yname)
        m = np.where(mask(reference), 1.0, np.nan)
        ax.pcolormesh(rx, ry, m, cmap=ListedColormap(["0.7"]), shading="nearest")
    m = np.where(mask(ds), 1.0, np.nan)
    ax.pcolormesh(x, y, m, cmap=ListedColormap(["black"]), shading="nearest")
    ax.set_xlim(x.min(), x.max())
    ax.set_ylim(y.min(), y.max())
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    _title(ds, ax, title)
    return ax


def poincare(result, ax=None):
    """Poincaré (apex return) map with the diagonal, fixed points (filled: stable,
    open: unstable) and the undefined band below touchdown height shaded
    (seed Figs. 2.6/2.7).  ``result`` is a :class:`~leglab.FixedPoints`.  Returns the axes."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 5))
    s = result.samples
    lo, hi = s.domain
    ax.axvspan(0, lo, color="0.85", lw=0)
    ax.axhspan(0, lo, color="0.85", lw=0)
    ax.plot(s.apex_height, s.next_apex_height, color="tab:blue", label="P(y)")
    ax.plot([0, hi], [0, hi], color="tab:red", lw=1, label="y_{i+1} = y_i")
    for p in result.points:
        ax.plot(p.apex_height, p.apex_height, "o", ms=7, mec="k",
                mfc="k" if p.stable else "w", label=None)
    finite = s.next_apex_height[np.isfinite(s.next_apex_height)]
    top = max(hi, finite.max() if finite.size else hi)
    span = top - lo
    ax.set_xlim(lo - 0.15 * span, hi)
    ax.set_ylim(lo - 0.15 * span, top)
    ax.set_xlabel("y_apex,i [m]")
    ax.set_ylabel("y_apex,i+1 [m]")
    ax.legend(fontsize="small", loc="upper left")
    return ax


def hopper_map(ds, variable=None, ax=None, title=None):
    """A controlled hopper's map (:func:`leglab.stability_map` of a ``ControlledHopper``):
    its method's quantity (or ``variable``) over the grid, the angle of attack on x in
    degrees; a 1-D sweep gives the quantity against the parameter.  Returns the axes."""
    method = ds.attrs.get("method", "steps_to_fall")
    name, label, scale, cmap = _HOPPER_SHOWN.get(method, ("steps", "steps", 1.0, "gray_r"))
    if variable is not None:
        if variable not in ds:
            raise ValueError(f"variable must be one of {', '.join(ds.data_vars)}; got {variable!r}")
        name, label, scale = variable, variable, 1.0
    if name == "steps" and variable is None:
        ax = steps_map(ds, ax=ax, title=title)
        ax.figure.tight_layout()
        return ax
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4))
    values = ds[name].astype(float) * scale
    if len(ds.dims) == 1:
        return _line(ds, values.values, label, ax, title)
    xname, yname = _axes_of(ds)
    x, xl = _grid(ds, xname)
    y, yl = _grid(ds, yname)
    z = values.transpose(yname, xname).values
    if cmap == "RdBu_r":
        top = float(np.nanmax(np.abs(z))) if np.isfinite(z).any() else 1.0
        mesh = ax.pcolormesh(x, y, z, cmap=cmap, vmin=-top, vmax=top, shading="nearest")
    else:
        mesh = ax.pcolormesh(x, y, z, cmap=cmap, shading="nearest")
    ax.figure.colorbar(mesh, ax=ax, label=label)
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    _title(ds, ax, title)
    ax.figure.tight_layout()
    return ax
