#!/usr/bin/python3
"""riser report: figures like the seed paper's (Sec. 4, Figs. 4-20) from one riser HDF5 result,
and the axial gas pressure profile (Fig. 22, not in the paper).

Usage: /usr/bin/python3 riser_report.py RESULT.h5 -o DIR [--wavelet-probe NAME] [--track ID]
                                        [--max-snapshots N]

Writes DIR/figNN_*.png, DIR/index.html and DIR/report.md (same content: run summary, table of
cluster metrics per probe, the figures, and one line per skipped figure saying why).
Exit status: 0 done, 2 bad input (missing/unreadable file, not a riser result, bad flags),
3 failure (cannot write DIR, unexpected error).

Reads the public HDF5 contract of a result (docs/report.md); every group is optional, a figure
whose data is absent or too short is skipped with a reason, never a crash. The noise null model
(noise_dominated, null_*, dispersion_index, white_noise_psd, has_cluster_band, ...) is optional
too: probes it flags are marked on the table and the figures, older files get no marking.
Needs numpy, h5py and matplotlib from Debian (python3-numpy, python3-h5py,
python3-matplotlib); Agg backend only.
"""

import argparse
import html
import math
import os
import re
import sys
import tempfile

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_FAILED = 3


class BadInput(Exception):
    """The input is missing, unreadable or not a riser result (exit 2)."""


class Skip(Exception):
    """A figure cannot be drawn from this file; the message says why."""


# ----------------------------------------------------------------------------------------------
# Reading helpers: attributes come as numpy scalars, 1-element arrays or bytes.

def attr_scalar(obj, name, default=None):
    """A numeric attribute as a float (1-element arrays unwrapped), or default."""
    import numpy as np
    if obj is None or name not in obj.attrs:
        return default
    v = obj.attrs[name]
    try:
        a = np.asarray(v, dtype=float).ravel()
    except (TypeError, ValueError):
        return default
    if a.size == 0:
        return default
    return float(a[0])


def attr_array(obj, name):
    import numpy as np
    if obj is None or name not in obj.attrs:
        return None
    try:
        return np.asarray(obj.attrs[name], dtype=float).ravel()
    except (TypeError, ValueError):
        return None


def attr_uint64(obj, name, default=None):
    """An integer attribute exactly, as a Python int (a seed: never through a float). A signed
    64-bit attribute, as solver 0.3.0 and before wrote seeds, is read as its unsigned bits."""
    import numpy as np
    if obj is None or name not in obj.attrs:
        return default
    a = np.asarray(obj.attrs[name]).ravel()
    if a.size == 0 or a.dtype.kind not in "iu":
        return default
    v = int(a[0])
    return v + (1 << 64) if v < 0 else v


def attr_str(obj, name, default=""):
    import numpy as np
    if obj is None or name not in obj.attrs:
        return default
    v = obj.attrs[name]
    if isinstance(v, np.ndarray):
        if v.size == 0:
            return default
        v = v.ravel()[0]
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    return str(v)


def dataset(f, path):
    """A dataset as a float numpy array, or None when absent / not a dataset / not numeric."""
    import h5py
    import numpy as np
    obj = f.get(path)
    if obj is None or not isinstance(obj, h5py.Dataset):
        return None
    try:
        return np.asarray(obj[()], dtype=float)
    except (TypeError, ValueError):
        return None


def group(f, path):
    import h5py
    obj = f.get(path)
    return obj if isinstance(obj, h5py.Group) else None


def natural_key(s):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", s)]


def fmt(v, digits=4):
    """Numbers in the table: 4 significant digits, integers as integers, missing as a dash."""
    if v is None:
        return "–"
    if isinstance(v, (int,)) and not isinstance(v, bool):
        return str(v)
    if isinstance(v, float) and not math.isfinite(v):
        return "–"
    if isinstance(v, float) and v.is_integer() and abs(v) < 1e15:
        return str(int(v))
    return f"{v:.{digits}g}"


# ----------------------------------------------------------------------------------------------
# The probes: names like centre_y10 / wall_y10 (height in % of the riser).

class Probe:
    def __init__(self, name, x, y, family, percent, noise=None, noise_reason=""):
        self.name = name
        self.x = x            # m, from the eps_s attributes (may be None)
        self.y = y            # m
        self.family = family  # "centre", "wall" or the name's prefix
        self.percent = percent  # height in % from the name, or None
        # /clusters/NAME noise_dominated: True, False, or None when the file has no such
        # attribute (results written before the noise null model)
        self.noise = noise
        self.noise_reason = noise_reason

    def label(self):
        """The name, with "(noise-dominated)" when the null model flags the probe."""
        return self.name + (" (noise-dominated)" if self.noise else "")

    @property
    def height(self):
        """Height for plotting [m]; falls back to the name's percentage."""
        if self.y is not None:
            return self.y
        return self.percent


_PROBE_RE = re.compile(r"^(?P<family>.*?)_?y(?P<pct>\d+(?:\.\d+)?)$")


def classify(name):
    m = _PROBE_RE.match(name)
    if not m:
        return name, None
    fam = m.group("family") or name
    low = fam.lower()
    if low.startswith("centre") or low.startswith("center") or low.startswith("core"):
        fam = "centre"
    elif low.startswith("wall"):
        fam = "wall"
    return fam, float(m.group("pct"))


def list_probes(f):
    """Probes from /probes, /clusters, /spectra and /wavelet (union), sorted by family, height."""
    names = set()
    for top in ("probes", "clusters", "spectra", "wavelet"):
        g = group(f, top)
        if g is None:
            continue
        for k in g.keys():
            if top == "probes" and k == "time":
                continue
            names.add(k)
    probes = []
    for n in names:
        fam, pct = classify(n)
        x = y = None
        ds = f.get(f"probes/{n}/eps_s")
        if ds is not None:
            x = attr_scalar(ds, "x")
            y = attr_scalar(ds, "y")
        pg = group(f, f"probes/{n}")
        x = attr_scalar(pg, "x_m") if x is None else x
        y = attr_scalar(pg, "y_m") if y is None else y
        c = group(f, f"clusters/{n}")
        flag = attr_scalar(c, "noise_dominated")
        noise = None if flag is None or not math.isfinite(flag) else flag != 0
        probes.append(Probe(n, x, y, fam, pct, noise,
                            attr_str(c, "noise_reason") if noise else ""))
    order = {"centre": 0, "wall": 1}
    probes.sort(key=lambda p: (order.get(p.family, 2), p.family,
                               p.height if p.height is not None else 1e300, natural_key(p.name)))
    return probes


# ----------------------------------------------------------------------------------------------
# The run summary and the cluster-metric table.

METRIC_COLUMNS = [
    ("probe", "probe"),
    ("x_m", "x [m]"),
    ("y_m", "y [m]"),
    ("noise", "noise"),
    ("count", "clusters"),
    ("time_fraction", "time fraction"),
    ("null_time_fraction", "null time fraction"),
    ("frequency_hz", "frequency [Hz]"),
    ("null_frequency_hz", "null freq [Hz]"),
    ("mean_duration_s", "mean duration [s]"),
    ("mean_eps_s_in_cluster", "mean eps_s in cluster"),
    ("threshold", "threshold eps_s"),
    ("mean_parcels", "parcels/sample"),
    ("dispersion_index", "dispersion"),
    ("dominant_hz", "PSD dominant [Hz]"),
    ("wavelet_cluster_hz", "wavelet cluster [Hz]"),
    ("wavelet_band", "wavelet band [Hz]"),
]


def metric_rows(f, probes):
    rows = []
    for p in probes:
        c = group(f, f"clusters/{p.name}")
        s = group(f, f"spectra/{p.name}")
        w = group(f, f"wavelet/{p.name}")
        if c is None and s is None and w is None:
            continue
        pg = group(f, f"probes/{p.name}")
        row = {"probe": p.name, "x_m": p.x, "y_m": p.y, "noise": p.noise,
               "noise_reason": p.noise_reason}
        for key in ("count", "time_fraction", "frequency_hz", "mean_duration_s",
                    "mean_eps_s_in_cluster", "threshold", "null_time_fraction",
                    "null_frequency_hz", "dispersion_index"):
            row[key] = attr_scalar(c, key)
        if row["dispersion_index"] is None:
            row["dispersion_index"] = attr_scalar(pg, "dispersion_index")
        row["mean_parcels"] = attr_scalar(pg, "mean_parcels")
        if row["count"] is not None:
            row["count"] = int(round(row["count"]))
            if row["count"] == 0:
                row["mean_eps_s_in_cluster"] = None  # no cluster: no mean inside one
        # dominant_hz is written only for a significant peak, cluster_frequency_hz only when a
        # cluster band was found: absent from a group that exists means "none"
        row["dominant_hz"] = attr_scalar(s, "dominant_hz")
        if s is not None and row["dominant_hz"] is None:
            row["dominant_hz"] = NOT_SIGNIFICANT
        has_band = wavelet_has_band(w)
        row["wavelet_cluster_hz"] = attr_scalar(w, "cluster_frequency_hz") if has_band else None
        if w is not None and row["wavelet_cluster_hz"] is None:
            row["wavelet_cluster_hz"] = NO_BAND
        band = None
        lvl = attr_scalar(w, "cluster_level")
        if has_band and lvl is not None:
            ds = w.get(f"detail_{int(round(lvl))}")
            b = attr_array(ds, "band_hz") if ds is not None else None
            if b is None or b.size < 2:
                b = attr_array(w, "cluster_band_hz")
            if b is not None and b.size >= 2:
                band = (float(b[0]), float(b[1]))
        row["wavelet_band"] = band
        rows.append(row)
    return rows


def wavelet_has_band(w):
    """Whether /wavelet/NAME names a cluster band: has_cluster_band when the file has it, else
    (older results) a cluster_level >= 1."""
    if w is None:
        return False
    has = attr_scalar(w, "has_cluster_band")
    if has is not None:
        return has == 1
    lvl = attr_scalar(w, "cluster_level")
    return lvl is not None and lvl >= 1


NOT_SIGNIFICANT = "none (not significant)"
NO_BAND = "no band"


def table_legend(rows):
    """The line under the table: the noise flag always, the "none" texts when they occur."""
    text = ("noise = yes marks a noise-dominated probe (null model): its cluster statistics "
            "are not distinguishable from the same analysis on noise, i.e. on the signal's own "
            "samples permuted (null time fraction, null freq: means over the permuted copies), "
            "or its variance is within twice its Poisson counting floor (dispersion: observed "
            "variance of the window's parcel count / its Poisson variance; parcels/sample: mean "
            "parcel count in the probe's window). Blank: the file carries no null model.")
    if any(r.get("dominant_hz") == NOT_SIGNIFICANT for r in rows):
        text += (f" PSD dominant \"{NOT_SIGNIFICANT}\": the largest Welch peak is not "
                 "significantly above white noise of the same variance (p >= 0.01 over the "
                 "bins).")
    if any(r.get("wavelet_cluster_hz") == NO_BAND for r in rows):
        text += (f" Wavelet \"{NO_BAND}\": no detail level stands out from the white-noise "
                 "variance of the permuted signal.")
    return text + " See docs/analysis.md."


def noise_notes(rows):
    """(probe, reason) of the flagged probes, for the lines under the legend."""
    return [(r["probe"], r.get("noise_reason") or "no reason recorded")
            for r in rows if r.get("noise")]


def cell_text(row, key):
    v = row.get(key)
    if key == "probe":
        return str(v)
    if key == "noise":
        return "" if v is None else ("yes" if v else "no")
    if isinstance(v, str):
        return v
    if key == "wavelet_band":
        return "–" if v is None else f"{fmt(v[0])}–{fmt(v[1])}"
    return fmt(v)


def run_summary(f, path):
    case = attr_str(f, "case_textproto")
    m = re.search(r'^\s*name:\s*"([^"]*)"', case, re.M)
    items = [("result file", os.path.abspath(path))]
    if m:
        items.append(("case", m.group(1)))
    d = re.search(r'^\s*description:\s*"([^"]*)"', case, re.M)
    if d:
        items.append(("description", d.group(1)))
    for key, label in (("solver_version", "solver"), ("case_sha256", "case sha256")):
        v = attr_str(f, key)
        if v:
            items.append((label, v))
    seed = attr_uint64(f, "seed")
    if seed is not None:
        items.append(("seed", str(seed)))
        items.append(("reproduce", f"riser reproduce {os.path.basename(path)}"))
    for key, label in (("steps", "steps"), ("wall_time_s", "wall time [s]")):
        v = attr_scalar(f, key)
        if v is not None:
            items.append((label, fmt(v)))
    t = dataset(f, "probes/time")
    if t is not None and t.size:
        items.append(("probe samples", f"{t.size} from {fmt(float(t[0]))} s to "
                                       f"{fmt(float(t[-1]))} s"))
    c = group(f, "clusters")
    if c is not None:
        for k in c.keys():
            obs = attr_scalar(c[k], "observation_s")
            sig = attr_scalar(c[k], "sigma_multiplier")
            if obs is not None:
                items.append(("cluster observation [s]", fmt(obs)))
            if sig is not None:
                items.append(("Soong threshold", f"time mean + {fmt(sig)} sigma"))
            break
    extra = []
    for gname in ("mass_balance", "timings"):
        g = group(f, gname)
        if g is None or not len(g.attrs):
            continue
        vals = []
        for k in sorted(g.attrs.keys()):
            v = attr_scalar(g, k)
            vals.append((k, fmt(v) if v is not None else attr_str(g, k)))
        extra.append((gname, vals))
    return items, case, extra


# ----------------------------------------------------------------------------------------------
# Figures. Each function returns (filename, caption) or raises Skip(reason).

def savefig(fig, out_dir, name):
    import matplotlib.pyplot as plt
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return name


def probe_time(f):
    t = dataset(f, "probes/time")
    if t is None or t.size == 0:
        raise Skip("no /probes/time in the file")
    return t


def family_probes(probes, family, f, need="eps_s"):
    import h5py
    return [p for p in probes if p.family == family
            and isinstance(f.get(f"probes/{p.name}/{need}"), h5py.Dataset)]


def cluster_intervals(f, name, t0):
    """Cluster intervals on the probe time axis. start_s / end_s count from the first sample
    of the signal (analysis/clusters.h), so they are shifted by the first probe time t0."""
    s = dataset(f, f"clusters/{name}/start_s")
    e = dataset(f, f"clusters/{name}/end_s")
    if s is None or e is None or s.shape != e.shape:
        return []
    return [(t0 + a, t0 + b) for a, b in zip(s.ravel().tolist(), e.ravel().tolist())]


def fig_snapshots(f, out_dir, opts):
    import matplotlib.pyplot as plt
    import numpy as np
    g = group(f, "snapshots")
    if g is None or not len(g):
        raise Skip("no /snapshots in the file")
    x = dataset(f, "grid/x")
    y = dataset(f, "grid/y")
    if x is None or y is None:
        raise Skip("no /grid/x or /grid/y in the file")
    shape = (y.size, x.size)
    keys = sorted((k for k in g.keys()
                   if getattr(g[k].get("eps_s"), "shape", None) == shape), key=natural_key)
    if not keys:
        raise Skip(f"no snapshot holds an eps_s of ny x nx = {shape}")
    n = max(1, opts.max_snapshots)
    if len(keys) > n:
        idx = np.unique(np.round(np.linspace(0, len(keys) - 1, n)).astype(int))
        keys = [keys[i] for i in idx]
    nx, ny = x.size, y.size
    dx = (x[1] - x[0]) if nx > 1 else 1.0
    dy = (y[1] - y[0]) if ny > 1 else 1.0
    extent = [x[0] - dx / 2, x[-1] + dx / 2, y[0] - dy / 2, y[-1] + dy / 2]
    vmax = 0.0
    for k in keys:
        vmax = max(vmax, float(np.nanmax(dataset(f, f"snapshots/{k}/eps_s"))))
    vmax = vmax if vmax > 0 else 1.0
    sx = max(1, nx // 8)
    sy = max(1, ny // 30)
    ncol = 3 * len(keys)
    fig, axes = plt.subplots(1, ncol, figsize=(max(6.0, 1.35 * ncol), 9.5), squeeze=False,
                             sharey=True)
    axes = axes[0]
    im = None
    for j, k in enumerate(keys):
        t = attr_scalar(g[k], "time_s")
        eps = dataset(f, f"snapshots/{k}/eps_s")
        X, Y = np.meshgrid(x[::sx], y[::sy])
        panels = [("vp", "particles"), ("ug", "gas"), (None, "eps_s")]
        for i, (pre, label) in enumerate(panels):
            ax = axes[3 * j + i]
            if pre is None:
                im = ax.imshow(eps, origin="lower", extent=extent, aspect="auto", cmap="viridis",
                               vmin=0.0, vmax=vmax, interpolation="nearest")
            else:
                u = dataset(f, f"snapshots/{k}/{pre}_x")
                v = dataset(f, f"snapshots/{k}/{pre}_y")
                if u is None or v is None or u.shape != eps.shape or v.shape != eps.shape:
                    ax.text(0.5, 0.5, f"no {pre}_x/{pre}_y", ha="center", va="center",
                            transform=ax.transAxes, rotation=90)
                else:
                    uu = u[::sy, ::sx]
                    vv = v[::sy, ::sx]
                    if pre == "vp":  # no particle velocity where there are no particles
                        mask = eps[::sy, ::sx] <= 0
                        uu = np.ma.masked_where(mask, uu)
                        vv = np.ma.masked_where(mask, vv)
                    # arrows in screen space, the 98th-percentile speed about 2.5 arrow
                    # spacings long (the flow is mostly axial, the panels narrow)
                    sp = np.hypot(np.ma.filled(uu, np.nan), np.ma.filled(vv, np.nan))
                    sp = sp[np.isfinite(sp)]
                    ref = float(np.percentile(sp, 98)) if sp.size else 0.0
                    ncols = X.shape[1]
                    ax.quiver(X, Y, uu, vv, color="C0" if pre == "vp" else "C3",
                              angles="uv", pivot="mid", units="width", width=0.03,
                              scale_units="width",
                              scale=(ref * ncols / 2.5) if ref > 0 else None)
                    if ref > 0:
                        ax.set_xlabel(f"|v|98% = {ref:.2g} m/s", fontsize=6)
                ax.set_xlim(extent[0], extent[1])
                ax.set_ylim(extent[2], extent[3])
            ax.set_xticks([extent[0], extent[1]])
            ax.tick_params(axis="x", labelsize=6)
            title = label if t is None else f"{label}\nt={t:.3g} s"
            ax.set_title(title, fontsize=8)
    axes[0].set_ylabel("height y [m]")
    fig.suptitle("Fig. 4: particle velocity, gas velocity and particle concentration", fontsize=10)
    fig.subplots_adjust(left=0.08, right=0.9, top=0.9, bottom=0.05, wspace=0.25)
    if im is not None:
        cax = fig.add_axes([0.92, 0.2, 0.015, 0.6])
        fig.colorbar(im, cax=cax, label="eps_s")
    return savefig(fig, out_dir, "fig04_snapshots.png"), (
        f"Snapshots {', '.join(keys)}: per time, particle velocity (left), gas velocity (middle) "
        f"and the solids fraction eps_s (right).")


def fig_track(f, out_dir, opts):
    import matplotlib.pyplot as plt
    import numpy as np
    g = group(f, "tracks")
    if g is None or not len(g):
        raise Skip("no /tracks in the file")
    cands = []
    for k in g.keys():
        t = g[k].get("t")
        if t is not None and g[k].get("y") is not None and g[k].get("vy") is not None:
            cands.append((t.shape[0] if t.shape else 0, k))
    if not cands:
        raise Skip("the tracks hold no t, y, vy")
    if opts.track is not None:
        if opts.track not in g:
            raise Skip(f"no track {opts.track!r} in /tracks")
        tid = opts.track
    else:
        tid = sorted(cands, key=lambda c: (-c[0], natural_key(c[1])))[0][1]
    t = dataset(f, f"tracks/{tid}/t")
    y = dataset(f, f"tracks/{tid}/y")
    vy = dataset(f, f"tracks/{tid}/vy")
    xs = dataset(f, f"tracks/{tid}/x")
    if t is None or y is None or vy is None or t.ndim != 1 or t.size < 2:
        raise Skip(f"track {tid} has fewer than 2 samples")
    n = min(t.size, y.size, vy.size)
    t, y, vy = t[:n], y.ravel()[:n], vy.ravel()[:n]
    if xs is not None:
        xs = xs.ravel()[:n] if xs.size >= n else None
    # eps_s of the parcel's cell: from the track itself if stored, else the snapshot of the same
    # instant (where there is one) and the time-mean field at the parcel's cell.
    eps_inst = dataset(f, f"tracks/{tid}/eps_s")
    if eps_inst is not None:
        eps_inst = eps_inst.ravel()[:n] if eps_inst.size >= n else None
    gx = dataset(f, "grid/x")
    gy = dataset(f, "grid/y")
    eps_mean = None
    snap_t, snap_e = [], []
    if xs is not None and gx is not None and gy is not None and gx.size and gy.size:
        ix = np.array([int(np.argmin(np.abs(gx - xv))) for xv in xs])
        iy = np.array([int(np.argmin(np.abs(gy - yv))) for yv in y])
        m = dataset(f, "mean/eps_s")
        if m is not None and m.shape == (gy.size, gx.size):
            eps_mean = m[iy, ix]
        sg = group(f, "snapshots")
        if eps_inst is None and sg is not None and t.size > 1:
            half = 0.5 * float(np.median(np.diff(t)))
            for k in sg.keys():
                ts = attr_scalar(sg[k], "time_s")
                e = dataset(f, f"snapshots/{k}/eps_s")
                if ts is None or e is None or e.shape != (gy.size, gx.size):
                    continue
                j = int(np.argmin(np.abs(t - ts)))
                if abs(t[j] - ts) <= half:
                    snap_t.append(t[j])
                    snap_e.append(e[iy[j], ix[j]])
    have_eps = eps_inst is not None or eps_mean is not None or snap_t
    nrow = 3 if have_eps else 2
    fig, axes = plt.subplots(nrow, 1, figsize=(7, 2.2 * nrow + 0.6), sharex=True)
    axes[0].plot(t, y, "C0")
    axes[0].set_ylabel("y [m]")
    axes[1].plot(t, vy, "C1")
    axes[1].axhline(0, color="0.6", lw=0.8)
    axes[1].set_ylabel("v_y [m/s]")
    if have_eps:
        ax = axes[2]
        if eps_inst is not None:
            ax.plot(t, eps_inst, "C2", label="eps_s of the parcel's cell")
        if eps_mean is not None:
            ax.plot(t, eps_mean, "C7", ls="--", label="time-mean eps_s at the parcel's cell")
        if snap_t:
            ax.plot(snap_t, snap_e, "C2o", label="eps_s of the cell in a snapshot")
        ax.set_ylabel("eps_s")
        ax.legend(fontsize=7)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"Fig. 5: tracked parcel {tid}", fontsize=10)
    fig.tight_layout()
    return savefig(fig, out_dir, "fig05_track.png"), (
        f"Tracked parcel {tid} ({t.size} samples): height, axial velocity"
        + (" and the eps_s of its cell" if have_eps else "") + " against time.")


def _signals_figure(f, out_dir, probes, family, fignum, fname, where):
    import matplotlib.pyplot as plt
    t = probe_time(f)
    ps = family_probes(probes, family, f)
    if not ps:
        raise Skip(f"no {family} probes with eps_s in /probes")
    if t.size < 2:
        raise Skip(f"only {t.size} probe sample(s)")
    ps = sorted(ps, key=lambda p: -(p.height or 0))  # top first, as the riser stands
    fig, axes = plt.subplots(len(ps), 1, figsize=(8, 1.5 * len(ps) + 1.0), sharex=True,
                             squeeze=False)
    for ax, p in zip(axes[:, 0], ps):
        e = dataset(f, f"probes/{p.name}/eps_s")
        n = min(e.size, t.size)
        ax.plot(t[:n], e[:n], "k", lw=0.8)
        thr = attr_scalar(group(f, f"clusters/{p.name}"), "threshold")
        if thr is not None:
            ax.axhline(thr, color="C3", lw=0.8, ls="--")
        for a, b in cluster_intervals(f, p.name, float(t[0])):
            ax.axvspan(a, b, color="C3", alpha=0.2, lw=0)
        lab = p.name if p.y is None else f"{p.name}\ny={p.y:.3g} m"
        if p.noise:
            lab += "\n(noise-dominated)"
            ax.text(0.995, 0.96, "noise-dominated (null model)", transform=ax.transAxes,
                    ha="right", va="top", fontsize=7, color="0.35",
                    bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.6", alpha=0.85))
        ax.set_ylabel(lab, fontsize=7)
        ax.tick_params(labelsize=7)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(f"Fig. {fignum}: eps_s {where} (dashed: Soong threshold, shaded: clusters)",
                 fontsize=10)
    fig.tight_layout()
    flagged = [p.name for p in ps if p.noise]
    return savefig(fig, out_dir, fname), (
        f"Instantaneous solids fraction eps_s {where} at {len(ps)} heights, with the cluster "
        f"threshold and the detected clusters."
        + (f" Noise-dominated (null model): {', '.join(flagged)}." if flagged else ""))


def fig_wall_signals(f, out_dir, opts, probes):
    return _signals_figure(f, out_dir, probes, "wall", 6, "fig06_eps_wall.png", "near the wall")


def fig_centre_signals(f, out_dir, opts, probes):
    return _signals_figure(f, out_dir, probes, "centre", 7, "fig07_eps_centre.png",
                           "at the centre")


def profile_rows(f, probes, gy):
    """Rows of the grid for the lateral profiles: the probe heights, else 5 even heights."""
    import numpy as np
    hs = sorted({round(p.y, 9) for p in probes if p.y is not None})
    if not hs:
        lo, hi = gy[0], gy[-1]
        hs = list(lo + (hi - lo) * np.array([0.1, 0.3, 0.5, 0.7, 0.9]))
    rows = []
    for h in hs:
        j = int(np.argmin(np.abs(gy - h)))
        if j not in [r[0] for r in rows]:
            rows.append((j, float(gy[j])))
    return rows


def _profile_figure(f, out_dir, probes, field, fignum, fname, ylabel, title, mask_empty):
    import matplotlib.pyplot as plt
    import numpy as np
    m = dataset(f, f"mean/{field}")
    gx = dataset(f, "grid/x")
    gy = dataset(f, "grid/y")
    if m is None:
        raise Skip(f"no /mean/{field} in the file")
    if gx is None or gy is None:
        raise Skip("no /grid/x or /grid/y in the file")
    if m.ndim != 2 or m.shape != (gy.size, gx.size):
        raise Skip(f"/mean/{field} is {m.shape}, not ny x nx = ({gy.size}, {gx.size})")
    par = dataset(f, "mean/parcels") if mask_empty else None
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for j, h in profile_rows(f, probes, gy):
        prof = m[j].copy()
        if par is not None and par.shape == m.shape:
            prof[par[j] <= 0] = np.nan  # no parcels ever in the cell: no particle velocity
        ax.plot(gx, prof, marker=".", label=f"y = {h:.3g} m")
    ax.set_xlabel("x [m]")
    ax.set_ylabel(ylabel)
    ax.set_title(f"Fig. {fignum}: {title}", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return savefig(fig, out_dir, fname), f"{title} across the width at several heights."


def fig_mean_eps(f, out_dir, opts, probes):
    return _profile_figure(f, out_dir, probes, "eps_s", 8, "fig08_mean_eps_profiles.png",
                           "time-mean eps_s", "Time-mean solids fraction", False)


def fig_mean_vy(f, out_dir, opts, probes):
    return _profile_figure(f, out_dir, probes, "vp_y", 10, "fig10_mean_vp_y_profiles.png",
                           "time-mean v_p,y [m/s]", "Time-mean axial particle velocity", True)


def fig_probe_velocities(f, out_dir, opts, probes):
    import matplotlib.pyplot as plt
    import numpy as np
    t = probe_time(f)
    pick = []
    for fam in ("wall", "centre"):
        ps = [p for p in family_probes(probes, fam, f, "vp_y")
              if f.get(f"probes/{p.name}/vp_x") is not None]
        if ps:
            # the probe nearest mid-height
            ref = [p.percent if p.percent is not None else 0 for p in ps]
            k = int(np.argmin(np.abs(np.array(ref, dtype=float) - 50.0)))
            pick.append(ps[k])
    if not pick:
        raise Skip("no wall or centre probes with vp_x and vp_y in /probes")
    if t.size < 2:
        raise Skip(f"only {t.size} probe sample(s)")
    fig, axes = plt.subplots(len(pick), 2, figsize=(9, 2.4 * len(pick) + 0.8), sharex=True,
                             squeeze=False)
    for r, p in enumerate(pick):
        par = dataset(f, f"probes/{p.name}/parcels")
        for c, comp in enumerate(("vp_x", "vp_y")):
            v = dataset(f, f"probes/{p.name}/{comp}")
            n = min(v.size, t.size)
            v = v[:n].copy()
            if par is not None and par.size >= n:
                v[par[:n] <= 0] = np.nan  # no parcel in the probe's cell at that sample
            ax = axes[r, c]
            ax.plot(t[:n], v, "C0" if c == 0 else "C1", lw=0.8, marker=".", ms=2)
            ax.axhline(0, color="0.6", lw=0.6)
            ax.set_ylabel(f"{'lateral' if c == 0 else 'axial'} v [m/s]", fontsize=8)
            ax.set_title(p.name + ("" if p.y is None else f" (y={p.y:.3g} m)"), fontsize=8)
    for c in range(2):
        axes[-1, c].set_xlabel("t [s]")
    fig.suptitle("Fig. 9: instantaneous particle velocity near the wall and at the centre "
                 "(gaps: no parcel in the cell)", fontsize=9)
    fig.tight_layout()
    return savefig(fig, out_dir, "fig09_probe_velocities.png"), (
        "Lateral (v_x) and axial (v_y) particle velocity in the probe cells "
        + " and ".join(p.name for p in pick) + ".")


def fig_histograms(f, out_dir, opts, probes):
    import matplotlib.pyplot as plt
    import numpy as np
    comps = []
    for comp, label in (("vp_x", "lateral v_p,x"), ("vp_y", "axial v_p,y")):
        e = dataset(f, f"histograms/{comp}/edges")
        c = dataset(f, f"histograms/{comp}/counts")
        if e is None or c is None or e.size != c.size + 1 or c.size == 0:
            continue
        if not np.nansum(c) > 0:
            continue
        comps.append((comp, label, e, c, group(f, f"histograms/{comp}")))
    if not comps:
        raise Skip("no non-empty /histograms/vp_x or /histograms/vp_y")
    fig, axes = plt.subplots(1, len(comps), figsize=(5 * len(comps), 4), squeeze=False)
    notes = []
    for ax, (comp, label, e, c, g) in zip(axes[0], comps):
        w = np.diff(e)
        total = float(np.sum(c))
        dens = c / (total * w)
        centres = 0.5 * (e[:-1] + e[1:])
        mu = attr_scalar(g, "mean")
        sd = attr_scalar(g, "sigma")
        if mu is None or sd is None:  # from the binned counts
            mu = float(np.sum(c * centres) / total)
            sd = float(np.sqrt(np.sum(c * (centres - mu) ** 2) / max(total - 1, 1)))
        ax.bar(centres, dens, width=w, color="C0", alpha=0.6, label="simulation")
        if sd > 0:
            xx = np.linspace(e[0], e[-1], 400)
            ax.plot(xx, np.exp(-0.5 * ((xx - mu) / sd) ** 2) / (sd * math.sqrt(2 * math.pi)),
                    "C3", label="Gaussian")
        nz = np.nonzero(c > 0)[0]
        lo, hi = e[nz[0]], e[nz[-1] + 1]
        pad = 0.1 * (hi - lo) if hi > lo else 1.0
        ax.set_xlim(max(e[0], lo - pad), min(e[-1], hi + pad))
        ax.set_xlabel(f"{label} [m/s]")
        ax.set_ylabel("probability density [s/m]")
        ax.text(0.02, 0.97, f"mean = {mu:.4g} m/s\nσ = {sd:.4g} m/s\nN = {int(total)}",
                transform=ax.transAxes, va="top", fontsize=8)
        ax.legend(fontsize=7, loc="upper right")
        notes.append(f"{comp}: mean {mu:.4g} m/s, σ {sd:.4g} m/s")
    fig.suptitle("Fig. 11: histograms of lateral and axial particle velocity", fontsize=10)
    fig.tight_layout()
    return savefig(fig, out_dir, "fig11_velocity_histograms.png"), (
        "Velocity histograms (normalised) with the Gaussian of the same mean and σ; "
        + "; ".join(notes) + ".")


def nonempty_bins(f, top, fields):
    import numpy as np
    eps = dataset(f, f"{top}/eps_s_bin")
    if eps is None:
        raise Skip(f"no /{top}/eps_s_bin in the file")
    vals = {}
    for fld in fields:
        v = dataset(f, f"{top}/{fld}")
        if v is not None and v.shape == eps.shape:
            vals[fld] = v
    cnt = dataset(f, f"{top}/count")
    keep = np.isfinite(eps)
    if cnt is not None and cnt.shape == eps.shape:
        keep &= cnt > 0
    if not keep.any():
        raise Skip(f"every /{top} bin is empty")
    return eps[keep], {k: v[keep] for k, v in vals.items()}, cnt


def point_temperatures(f, probes):
    """[(probe, time-mean eps_s, theta)] of Eq. (32) at each probe over the record
    (/probes/NAME theta_eq32_m2_s2; results written before it have none), probes that saw parcels
    only."""
    import numpy as np
    out = []
    for p in probes:
        g = group(f, f"probes/{p.name}")
        th = attr_scalar(g, "theta_eq32_m2_s2") if g is not None else None
        eps = dataset(f, f"probes/{p.name}/eps_s")
        if th is not None and th > 0 and eps is not None and eps.size:
            out.append((p, float(np.mean(eps)), th))
    return out


def fig_granular(f, out_dir, opts, probes):
    import matplotlib.pyplot as plt
    eps, vals, _ = nonempty_bins(f, "granular", ["theta"])
    if "theta" not in vals:
        raise Skip("no /granular/theta in the file")
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.plot(eps, vals["theta"], "o-", color="C0", label="per cell, instantaneous")
    pts = point_temperatures(f, probes)
    for k, fam in enumerate(sorted({p.family for p, _, _ in pts})):
        xy = [(e, t) for p, e, t in pts if p.family == fam]
        ax.plot(*zip(*xy), "D", ls="none", color=f"C{k + 1}", ms=4,
                label=f"at a point over time, {fam} probes")
    ax.set_xlabel("eps_s (a probe: its time mean)")
    ax.set_ylabel("granular temperature θ [m²/s²]")
    ax.set_title("Fig. 12: granular temperature (Eq. 32) against eps_s", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    point = (f" Beside it, θ at {len(pts)} probes from the velocity histograms of each window over "
             f"the record (the paper's reading of Eq. 32).") if pts else ""
    return savefig(fig, out_dir, "fig12_granular_temperature.png"), (
        f"θ = σ_y²/3 + 2σ_x²/3 per eps_s bin ({eps.size} non-empty bins).{point}")


def fig_collisions(f, out_dir, opts, probes):
    import matplotlib.pyplot as plt
    import numpy as np
    series = [("frequency", "DSMC, Eq. 2 with g0", "C0", "o-"),
              ("frequency_g0_1", "DSMC, Eq. 2 with g0 = 1", "C1", "s--"),
              ("ktgf", "kinetic theory, Eq. 33", "C3", "^:")]
    eps, vals, _ = nonempty_bins(f, "collisions", [s[0] for s in series])
    if not vals:
        raise Skip("no /collisions/frequency, frequency_g0_1 or ktgf in the file")
    # The same binned on the DSMC's own eps_s (its cell's count), where the file has it: drawn
    # solid, the field-binned ones faint.
    try:
        d_eps, d_vals, _ = nonempty_bins(f, "collisions_dsmc_eps", [s[0] for s in series])
    except Skip:
        d_eps, d_vals = None, {}
    fig, ax = plt.subplots(figsize=(6, 4.2))
    allpos = all(np.all(v[np.isfinite(v)] > 0) for v in list(vals.values()) + list(d_vals.values()))
    faint = {"alpha": 0.4} if d_vals else {}
    for key, label, color, style in series:
        if key in vals:
            ax.plot(eps, vals[key], style, color=color,
                    label=label + (" (gas field's eps_s)" if d_vals else ""), **faint)
        if key in d_vals:
            ax.plot(d_eps, d_vals[key], style, color=color, lw=2, label=label + " (DSMC's eps_s)")
    if allpos:
        ax.set_yscale("log")
    ax.set_xlabel("eps_s")
    ax.set_ylabel("collision frequency [1/s]")
    ax.set_title("Fig. 13: particle collision frequency against eps_s", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    dsmc = (f" Solid: binned on the DSMC's own eps_s of each cell ({d_eps.size} non-empty bins), "
            f"the one Eq. 2-3 were evaluated with; faint: on the gas field's.") if d_vals else ""
    return savefig(fig, out_dir, "fig13_collision_frequency.png"), (
        "Collision frequency per particle per eps_s bin: DSMC with g0 (Eq. 2), with g0 = 1, "
        f"and Eq. 33 ({eps.size} non-empty bins).{dsmc}")


def _cluster_height_figure(f, out_dir, probes, key, fignum, fname, label, title):
    import matplotlib.pyplot as plt
    import numpy as np
    if group(f, "clusters") is None:
        raise Skip("no /clusters in the file (run too short for cluster statistics?)")
    fams = {}
    for p in probes:
        c = group(f, f"clusters/{p.name}")
        if c is None or p.height is None:
            continue
        v = attr_scalar(c, key)
        cnt = attr_scalar(c, "count")
        if v is None:
            continue
        if key == "mean_eps_s_in_cluster" and (cnt is None or cnt <= 0):
            v = float("nan")
        fams.setdefault(p.family, []).append((p.height, v, bool(p.noise)))
    if not fams:
        raise Skip(f"no probe in /clusters has {key} and a height")
    if all(not np.isfinite(v) for pts in fams.values() for _, v, _ in pts):
        raise Skip("no cluster was detected at any probe (run too short?)")
    fig, ax = plt.subplots(figsize=(5, 5.5))
    styles = {"centre": ("C0", "o"), "wall": ("C3", "s")}
    any_noise = False
    for i, (fam, pts) in enumerate(sorted(fams.items())):
        pts.sort()
        col, mk = styles.get(fam, (f"C{i + 4}", "^"))
        vs = np.array([v for _, v, _ in pts], dtype=float)
        hs = np.array([h for h, _, _ in pts], dtype=float)
        noisy = np.array([n for _, _, n in pts], dtype=bool)
        ax.plot(vs, hs, "-", color=col, lw=1.2, zorder=1)
        ax.plot(vs[~noisy], hs[~noisy], mk, color=col, ms=7, ls="none", zorder=2)
        if noisy.any():  # hollow, grey-edged: the null model cannot tell them from noise
            any_noise = True
            ax.plot(vs[noisy], hs[noisy], mk, ms=8, ls="none", mfc="white", mec=col, mew=1.5,
                    zorder=3)
        ax.plot([], [], "-" + mk, color=col, label=fam)
    if any_noise:
        ax.plot([], [], "o", ms=8, ls="none", mfc="white", mec="0.3", mew=1.5,
                label="noise-dominated (null model)")
    ax.set_xlabel(label)
    ax.set_ylabel("height y [m]" if any(p.y is not None for p in probes) else "height [%]")
    ax.set_title(f"Fig. {fignum}: {title}", fontsize=10)
    ax.legend(fontsize=8)
    ax.set_xlim(left=0)
    fig.tight_layout()
    flagged = sorted(p.name for p in probes if p.noise and group(f, f"clusters/{p.name}"))
    return savefig(fig, out_dir, fname), (
        f"{title} against height, centre and wall probes."
        + (f" Hollow markers: noise-dominated probes (null model): {', '.join(flagged)}."
           if flagged else ""))


def fig_cluster_fraction(f, out_dir, opts, probes):
    return _cluster_height_figure(f, out_dir, probes, "time_fraction", 15,
                                  "fig15_cluster_time_fraction.png", "cluster time fraction",
                                  "Time fraction of clusters")


def fig_cluster_frequency(f, out_dir, opts, probes):
    return _cluster_height_figure(f, out_dir, probes, "frequency_hz", 16,
                                  "fig16_cluster_frequency.png", "cluster frequency [Hz]",
                                  "Cluster frequency")


def fig_cluster_eps(f, out_dir, opts, probes):
    return _cluster_height_figure(f, out_dir, probes, "mean_eps_s_in_cluster", 17,
                                  "fig17_cluster_mean_eps.png", "mean eps_s in clusters",
                                  "Mean eps_s in clusters")


def fig_psd(f, out_dir, opts, probes):
    import matplotlib.pyplot as plt
    import numpy as np
    fams = {}
    for p in probes:
        fr = dataset(f, f"spectra/{p.name}/freq_hz")
        ps = dataset(f, f"spectra/{p.name}/psd")
        if fr is None or ps is None or fr.shape != ps.shape:
            continue
        keep = (fr > 0) & np.isfinite(ps) & (ps > 0)
        if keep.sum() < 2:
            continue
        fams.setdefault(p.family, []).append((p, fr[keep], ps[keep]))
    if not fams:
        raise Skip("no /spectra with at least two positive frequencies (run too short?)")
    names = sorted(fams, key=lambda k: {"centre": 0, "wall": 1}.get(k, 2))
    fig, axes = plt.subplots(1, len(names), figsize=(5.5 * len(names), 4.2), squeeze=False)
    any_white = False
    for ax, fam in zip(axes[0], names):
        for i, (p, fr, ps) in enumerate(fams[fam]):
            sg = group(f, f"spectra/{p.name}")
            # dominant_hz is present only when the peak is significant (older files: always)
            dom = attr_scalar(sg, "dominant_hz")
            peak = attr_scalar(sg, "peak_hz")
            white = attr_scalar(sg, "white_noise_psd")
            lab = p.label()
            if dom is not None:
                lab += f", dominant {dom:.3g} Hz"
            elif peak is not None or white is not None:
                lab += ", no significant peak"
            line, = ax.loglog(fr, ps, lw=1, label=lab)
            if dom is not None and dom > 0:
                ax.axvline(dom, color=line.get_color(), lw=0.6, ls=":")
            if white is not None and math.isfinite(white) and white > 0:
                any_white = True
                ax.axhline(white, color=line.get_color(), lw=0.8, ls="--")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("PSD of eps_s [1/Hz]")
        ax.set_title(f"{fam} probes", fontsize=9)
        ax.legend(fontsize=6)
    fig.suptitle("Fig. 19: power spectral density of eps_s (dotted: dominant frequency where "
                 "significant" + ("; dashed: white-noise level" if any_white else "") + ")",
                 fontsize=10)
    fig.tight_layout()
    return savefig(fig, out_dir, "fig19_psd.png"), (
        "Welch power spectral density of each probe's eps_s signal, with its dominant frequency "
        "where the peak is significant"
        + (" and the white-noise level 2 var / fs (dashed)" if any_white else "") + ".")


def wavelet_probe(f, probes, requested):
    g = group(f, "wavelet")
    if g is None or not len(g):
        raise Skip("no /wavelet in the file")
    if requested is not None:
        if requested not in g:
            raise Skip(f"no /wavelet/{requested} in the file")
        return requested
    names = set(g.keys())
    for fam in ("wall", "centre"):
        ps = [p for p in probes if p.family == fam and p.name in names]
        if ps:
            ps.sort(key=lambda p: abs((p.percent if p.percent is not None else 0) - 50.0))
            return ps[0].name
    return sorted(names, key=natural_key)[0]


def fig_wavelet(f, out_dir, opts, probes):
    import matplotlib.pyplot as plt
    import numpy as np
    name = wavelet_probe(f, probes, opts.wavelet_probe)
    g = group(f, f"wavelet/{name}")
    details = sorted((k for k in g.keys() if re.fullmatch(r"detail_\d+", k)),
                     key=natural_key)
    approx = sorted((k for k in g.keys() if re.fullmatch(r"approx_\d+", k)), key=natural_key)
    if not details and not approx:
        raise Skip(f"/wavelet/{name} holds no detail_N or approx_N")
    comps = details + approx[-1:]
    sig = dataset(f, f"probes/{name}/eps_s")
    t = dataset(f, "probes/time")
    first = dataset(f, f"wavelet/{name}/{comps[0]}")
    n = sig.size if sig is not None and sig.ndim == 1 else first.size
    if t is None or t.size != n:
        t = np.arange(n, dtype=float)
        tlabel = "sample"
    else:
        tlabel = "t [s]"
    has_band = wavelet_has_band(g)
    clvl = attr_scalar(g, "cluster_level") if has_band else None
    lp = dataset(f, f"wavelet/{name}/level_p")
    lsig = dataset(f, f"wavelet/{name}/significant")
    rows = ([("eps_s", sig)] if sig is not None and sig.size == n else []) + \
        [(k, dataset(f, f"wavelet/{name}/{k}")) for k in comps]
    bad = [k for k, v in rows if v is None or v.ndim != 1 or v.size != n]
    if bad:
        raise Skip(f"/wavelet/{name}: {', '.join(bad)} not of the signal's length {n}")
    fig, axes = plt.subplots(len(rows), 1, figsize=(8, 1.1 * len(rows) + 1.2), sharex=True,
                             squeeze=False)
    for ax, (k, v) in zip(axes[:, 0], rows):
        hl = clvl is not None and k == f"detail_{int(round(clvl))}"
        ax.plot(t[:v.size], v, "C3" if hl else "k", lw=0.8)
        band = attr_array(g[k], "band_hz") if k in g else None
        lab = k if band is None or band.size < 2 else f"{k}\n{band[0]:.3g}–{band[1]:.3g} Hz"
        m = re.fullmatch(r"detail_(\d+)", k)
        j = int(m.group(1)) - 1 if m else -1
        if lp is not None and lp.ndim == 1 and 0 <= j < lp.size and math.isfinite(lp[j]):
            star = (lsig is not None and lsig.ndim == 1 and j < lsig.size and lsig[j] > 0)
            lab += f"\np = {lp[j]:.2g}" + (" *" if star else "")
        if hl:
            lab += "\n(clusters)"
        ax.set_ylabel(lab, fontsize=6, rotation=0, ha="right", va="center")
        ax.tick_params(labelsize=6)
    axes[-1, 0].set_xlabel(tlabel)
    wname = attr_str(g, "wavelet", "?")
    mode = attr_str(g, "mode", "?")
    cf = attr_scalar(g, "cluster_frequency_hz") if has_band else None
    sub = f"{wname}, {len(details)} levels, mode {mode}"
    if cf is not None:
        sub += f"; cluster frequency {cf:.3g} Hz"
    elif not has_band:
        sub += "; no cluster band"
    p = next((q for q in probes if q.name == name), None)
    shown = p.label() if p is not None else name
    fig.suptitle(f"Fig. 20: wavelet multi-resolution analysis of eps_s at {shown}\n({sub})",
                 fontsize=9)
    fig.tight_layout()
    fname = f"fig20_wavelet_{re.sub(r'[^A-Za-z0-9_.-]', '_', name)}.png"
    zs = " z: the level's variance against the permuted signal's, in null sd (* significant)." \
        if lp is not None else ""
    return savefig(fig, out_dir, fname), (
        f"Wavelet details and the final approximation of eps_s at probe {shown} ({sub}); "
        + ("the level carrying the cluster peaks is drawn in red." if clvl is not None else
           "no level is marked as the cluster band.") + zs)


# The axial pressure profile: not one of the paper's figures; the riser experiments' pressure-tap
# profile (pressure on x, height on y), numbered after the paper's last figure.

AXIAL_WEIGHT_LABEL = "weight of gas + solids (hydrostatic)"


def case_height(f):
    """geometry.height_m of the case text on / [m], or None."""
    case = attr_str(f, "case_textproto")
    g = re.search(r"\bgeometry\s*:?\s*\{([^}]*)\}", case)
    m = re.search(r"\bheight_m\s*:\s*([-+0-9.eE]+)", g.group(1)) if g else None
    try:
        h = float(m.group(1)) if m else None
    except ValueError:
        return None
    return h if h is not None and math.isfinite(h) and h > 0 else None


def axial_rows(f, ny):
    """(row heights [m], riser height H [m]) of the ny rows of a /mean profile: the cell centres
    /grid/y as the other /mean figures use them, H the case's geometry.height_m (else the top
    face of the grid); without /grid/y the centres (j + 0.5) H / ny."""
    import numpy as np
    gy = dataset(f, "grid/y")
    h = case_height(f)
    if gy is not None:
        gy = gy.ravel()
        if gy.size != ny:
            raise Skip(f"/mean/p_axial has {ny} rows but /grid/y {gy.size}")
        if h is None:
            dy = (gy[-1] - gy[0]) / (ny - 1) if ny > 1 else 2.0 * gy[0]
            h = float(gy[-1] + 0.5 * dy)
        return gy, h
    if h is None:
        raise Skip("no /grid/y and no geometry height_m in the case text: row heights unknown")
    return (np.arange(ny) + 0.5) * h / ny, h


def upper_half_gradient(y, p, h):
    """Least-squares slope dp/dy [Pa/m] over the rows at y >= H/2 (finite values), and the number
    of rows; (None, n) with fewer than 2 rows."""
    import numpy as np
    sel = (y >= 0.5 * h) & np.isfinite(p) & np.isfinite(y)
    n = int(sel.sum())
    if n < 2:
        return None, n
    ys, ps = y[sel], p[sel]
    dy = ys - ys.mean()
    den = float(np.dot(dy, dy))
    if den <= 0:
        return None, n
    return float(np.dot(dy, ps - ps.mean()) / den), n


def fig_axial_pressure(f, out_dir, opts):
    import matplotlib.pyplot as plt
    p = dataset(f, "mean/p_axial")
    if p is None:
        raise Skip("no /mean/p_axial in the file (no time-mean gas pressure stored)")
    if p.ndim != 1 or p.size < 1:
        raise Skip(f"/mean/p_axial is {p.shape}, not one value per grid row")
    ny = p.size
    y, h = axial_rows(f, ny)
    pw = dataset(f, "mean/p_axial_weight")
    weight_note = ""
    if pw is not None and pw.shape != (ny,):
        weight_note = (f" /mean/p_axial_weight is {pw.shape}, not ({ny},) like /mean/p_axial: "
                       "not drawn.")
        pw = None
    fig, ax = plt.subplots(figsize=(5, 5.5))
    ax.plot(p, y, "-", color="C0", lw=1.5, label="gas pressure (lateral mean)")
    if pw is not None:
        ax.plot(pw, y, "--", color="C3", lw=1.5, label=AXIAL_WEIGHT_LABEL)
    ax.axvline(0, color="0.6", lw=0.6)
    ax.axhline(0.5 * h, color="0.6", lw=0.6, ls=":", label="H/2 (gradients fitted above)")
    ax.set_ylim(0, h)
    ax.set_xlabel("p - p(outlet) [Pa]")
    ax.set_ylabel("height y [m]")
    ax.set_title("Fig. 22: axial gas pressure", fontsize=10)
    ax.legend(fontsize=8, loc="upper right")  # the profiles start at (0, H), top left
    fig.tight_layout()
    fname = savefig(fig, out_dir, "fig22_axial_pressure.png")

    caption = ("Time-mean gas pressure relative to the outlet against height, as a riser's "
               "pressure taps measure it. Solid: /mean/p_axial, the lateral mean of the "
               "time-mean gas pressure in each grid row.")
    if pw is not None:
        caption += (" Dashed: /mean/p_axial_weight, the pressure that the lateral-mean weight of "
                    "the gas and of the solids (as the gas feels them) would alone carry, "
                    "integrated from the outlet downwards: the hydrostatic expectation of the "
                    "momentum balance.")
    else:
        caption += (weight_note or " No /mean/p_axial_weight in the file: the weight of gas + "
                    "solids is not drawn.")
    caption += f" Dotted: y = H/2 = {fmt(0.5 * h)} m, H the riser height."
    if math.isfinite(p[0]):
        caption += (" Pressure drop over the riser, p(bottom row) - p(outlet): "
                    f"{fmt(float(p[0]))} Pa.")
    g, n = upper_half_gradient(y, p, h)
    gw = upper_half_gradient(y, pw, h)[0] if pw is not None else None
    if g is None:
        caption += f" Too few rows above H/2 ({n}) for a pressure gradient."
    else:
        caption += (f" Mean pressure gradient dp/dy over the upper half (rows at y >= H/2; "
                    f"least-squares slope over {n} rows; y upwards, so a pressure falling with "
                    f"height has dp/dy < 0): gas pressure {fmt(g)} Pa/m")
        if gw is not None:
            caption += f", weight of gas + solids {fmt(gw)} Pa/m"
            if gw != 0:
                caption += (f"; the gas pressure gradient is {fmt(g / gw)} times the carried "
                            f"weight's (difference {fmt(g - gw)} Pa/m)")
        elif pw is not None:
            caption += "; too few finite rows of /mean/p_axial_weight above H/2 for its gradient"
        caption += "."
    return fname, caption


FIGURES = [
    (4, "Snapshots of particle velocity, gas velocity and eps_s", fig_snapshots, False),
    (5, "Tracked parcel", fig_track, False),
    (6, "eps_s near the wall", fig_wall_signals, True),
    (7, "eps_s at the centre", fig_centre_signals, True),
    (8, "Time-mean eps_s across the width", fig_mean_eps, True),
    (9, "Instantaneous probe particle velocities", fig_probe_velocities, True),
    (10, "Time-mean axial particle velocity across the width", fig_mean_vy, True),
    (11, "Velocity histograms", fig_histograms, True),
    (12, "Granular temperature against eps_s", fig_granular, True),
    (13, "Collision frequency against eps_s", fig_collisions, True),
    (15, "Cluster time fraction against height", fig_cluster_fraction, True),
    (16, "Cluster frequency against height", fig_cluster_frequency, True),
    (17, "Mean eps_s in clusters against height", fig_cluster_eps, True),
    (19, "Power spectral density", fig_psd, True),
    (20, "Wavelet multi-resolution analysis", fig_wavelet, True),
    (22, "Axial gas pressure", fig_axial_pressure, False),
]


# ----------------------------------------------------------------------------------------------
# The page, as HTML and as Markdown.

def write_pages(out_dir, summary, rows, done, skipped):
    items, case, extra = summary
    e = html.escape
    # Markdown
    md = ["# riser report", ""]
    for k, v in items:
        md.append(f"- **{k}**: {v}")
    for gname, vals in extra:
        md.append(f"- **{gname}**: " + ", ".join(f"{k} = {v}" for k, v in vals))
    md += ["", "## Cluster metrics per probe", ""]
    if rows:
        md.append("| " + " | ".join(h for _, h in METRIC_COLUMNS) + " |")
        md.append("|" + "---|" * len(METRIC_COLUMNS))
        for r in rows:
            md.append("| " + " | ".join(cell_text(r, k) for k, _ in METRIC_COLUMNS) + " |")
        md += ["", table_legend(rows)]
        notes = noise_notes(rows)
        if notes:
            md += ["", "Noise-dominated probes:", ""]
            md += [f"- {name}: {why}" for name, why in notes]
    else:
        md.append("No cluster, spectrum or wavelet metrics in this file.")
    md += ["", "## Figures", ""]
    for num, title, fname, caption in done:
        md += [f"### Fig. {num}: {title}", "", f"![Fig. {num}]({fname})", "", caption, ""]
    if skipped:
        md += ["## Skipped figures", ""]
        for num, title, why in skipped:
            md.append(f"- Fig. {num} ({title}) skipped: {why}")
        md.append("")
    if case:
        md += ["## Case", "", "```", case.rstrip(), "```", ""]
    with open(os.path.join(out_dir, "report.md"), "w", encoding="utf-8") as fh:
        fh.write("\n".join(md))

    # HTML
    h = ["<!DOCTYPE html>", "<html lang=\"en\"><head><meta charset=\"utf-8\">",
         "<title>riser report</title>",
         "<style>body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}"
         "table{border-collapse:collapse;font-size:90%}td,th{border:1px solid #aaa;"
         "padding:2px 6px;text-align:right}td:first-child{text-align:left}"
         "tr.noise td{background:#eee;color:#555}p.legend{font-size:85%}"
         "img{max-width:100%}pre{background:#f4f4f4;padding:.5em;overflow:auto}</style>",
         "</head><body>", "<h1>riser report</h1>", "<ul>"]
    for k, v in items:
        h.append(f"<li><b>{e(k)}</b>: {e(str(v))}</li>")
    for gname, vals in extra:
        h.append(f"<li><b>{e(gname)}</b>: "
                 + ", ".join(f"{e(k)} = {e(str(v))}" for k, v in vals) + "</li>")
    h += ["</ul>", "<h2>Cluster metrics per probe</h2>"]
    if rows:
        h.append("<table><tr>" + "".join(f"<th>{e(t)}</th>" for _, t in METRIC_COLUMNS)
                 + "</tr>")
        for r in rows:
            cls = " class=\"noise\"" if r.get("noise") else ""
            h.append(f"<tr{cls}>" + "".join(f"<td>{e(cell_text(r, k))}</td>" for k, _ in
                                            METRIC_COLUMNS) + "</tr>")
        h.append("</table>")
        h.append(f"<p class=\"legend\">{e(table_legend(rows))}</p>")
        notes = noise_notes(rows)
        if notes:
            h += ["<p class=\"legend\">Noise-dominated probes:</p>", "<ul class=\"legend\">"]
            h += [f"<li>{e(name)}: {e(why)}</li>" for name, why in notes]
            h.append("</ul>")
    else:
        h.append("<p>No cluster, spectrum or wavelet metrics in this file.</p>")
    h.append("<h2>Figures</h2>")
    for num, title, fname, caption in done:
        h += [f"<h3>Fig. {num}: {e(title)}</h3>",
              f"<p><img src=\"{e(fname)}\" alt=\"Fig. {num}\"></p>", f"<p>{e(caption)}</p>"]
    if skipped:
        h += ["<h2>Skipped figures</h2>", "<ul>"]
        for num, title, why in skipped:
            h.append(f"<li>Fig. {num} ({e(title)}) skipped: {e(why)}</li>")
        h.append("</ul>")
    if case:
        h += ["<h2>Case</h2>", f"<pre>{e(case.rstrip())}</pre>"]
    h.append("</body></html>\n")
    with open(os.path.join(out_dir, "index.html"), "w", encoding="utf-8") as fh:
        fh.write("\n".join(h))


# ----------------------------------------------------------------------------------------------

def open_result(path):
    try:
        import h5py
    except ImportError as exc:  # pragma: no cover - environment problem, not input
        raise RuntimeError(f"h5py is not importable ({exc}); install python3-h5py and run "
                           "with /usr/bin/python3") from exc
    if not os.path.exists(path):
        raise BadInput(f"{path}: no such file")
    if os.path.isdir(path):
        raise BadInput(f"{path}: is a directory, not a result file")
    if not os.access(path, os.R_OK):
        raise BadInput(f"{path}: not readable")
    try:
        is_h5 = h5py.is_hdf5(path)
    except OSError as exc:
        raise BadInput(f"{path}: cannot be read ({exc})") from exc
    if not is_h5:
        raise BadInput(f"{path}: not an HDF5 file, so not a riser result")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise BadInput(f"{path}: cannot be opened as HDF5 ({exc})") from exc
    if "solver_version" not in f.attrs and "case_textproto" not in f.attrs:
        f.close()
        raise BadInput(f"{path}: not a riser result (no solver_version or case_textproto "
                       "attribute on /)")
    return f


def build_parser():
    p = argparse.ArgumentParser(prog="riser report",
                                description="Figures like the seed paper's from a riser result.")
    p.add_argument("result", help="RUN.h5 written by riser-worker")
    p.add_argument("-o", "--out", required=True, help="output directory (created if needed)")
    p.add_argument("--wavelet-probe", default=None,
                   help="probe of Fig. 20 (default: the wall probe nearest mid-height)")
    p.add_argument("--track", default=None, help="track id of Fig. 5 (default: the longest)")
    p.add_argument("--max-snapshots", type=int, default=4,
                   help="snapshots in Fig. 4 (evenly chosen; default 4)")
    return p


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        opts = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: 0 for --help, 2 for bad flags
        return int(exc.code) if isinstance(exc.code, int) else EXIT_BAD_INPUT
    prog = "riser report"
    try:
        f = open_result(opts.result)
    except BadInput as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RuntimeError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    try:
        try:
            os.makedirs(opts.out, exist_ok=True)
            probe_w = os.path.join(opts.out, ".riser_report_write_test")
            with open(probe_w, "w"):
                pass
            os.remove(probe_w)
        except OSError as exc:
            print(f"{prog}: cannot write to {opts.out}: {exc}", file=sys.stderr)
            return EXIT_FAILED

        if "MPLCONFIGDIR" not in os.environ:
            home_cfg = os.path.join(os.path.expanduser("~"), ".config", "matplotlib")
            parent = os.path.dirname(home_cfg)
            if not (os.access(home_cfg, os.W_OK) or
                    (not os.path.exists(home_cfg) and os.access(parent, os.W_OK))):
                os.environ["MPLCONFIGDIR"] = tempfile.mkdtemp(prefix="riser-mpl-")
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        plt.rcParams.update({"figure.max_open_warning": 0})

        probes = list_probes(f)
        done, skipped = [], []
        for num, title, fn, takes_probes in FIGURES:
            try:
                fname, caption = fn(f, opts.out, opts, probes) if takes_probes else \
                    fn(f, opts.out, opts)
                done.append((num, title, fname, caption))
                print(f"Fig. {num}: {os.path.join(opts.out, fname)}")
            except Skip as exc:
                skipped.append((num, title, str(exc)))
                print(f"Fig. {num} skipped: {exc}")
            except Exception as exc:  # a malformed dataset: say so, draw the others
                plt.close("all")
                skipped.append((num, title, f"could not be drawn ({type(exc).__name__}: "
                                            f"{exc})"))
                print(f"{prog}: Fig. {num} could not be drawn: {type(exc).__name__}: {exc}",
                      file=sys.stderr)
        rows = metric_rows(f, probes)
        summary = run_summary(f, opts.result)
        try:
            write_pages(opts.out, summary, rows, done, skipped)
        except OSError as exc:
            print(f"{prog}: cannot write the page in {opts.out}: {exc}", file=sys.stderr)
            return EXIT_FAILED
        print(f"{len(done)} figure(s), {len(skipped)} skipped; page "
              f"{os.path.join(opts.out, 'index.html')} and {os.path.join(opts.out, 'report.md')}")
        return EXIT_OK
    except Exception as exc:  # anything else is our failure, not the input's
        print(f"{prog}: failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    finally:
        f.close()


if __name__ == "__main__":
    sys.exit(main())
