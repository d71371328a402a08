"""Offscreen images of a run (matplotlib, Agg backend; no display needed)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _displacement_collections(ax, polys, colour_mm, live, w_max):
    """Live elements coloured by out-of-plane displacement (mm), eroded ones red; returns the
    coloured collection (for a colour bar)."""
    from matplotlib.collections import PolyCollection

    pc = PolyCollection(polys[live], array=colour_mm[live], cmap="viridis", edgecolors="none")
    pc.set_clim(0.0, w_max)
    ax.add_collection(pc)
    if np.any(~live):
        ax.add_collection(PolyCollection(polys[~live], facecolors="#d62728", edgecolors="none"))
    return pc


def _plan_view(ax):
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_xlabel("x, warp (mm)")
    ax.set_ylabel("y, weft (mm)")


def _save(fig, plt, path, dpi=110) -> Path:
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def displacement_map(result, path: str | Path, plies: list[int] | None = None) -> Path:
    """Top view of plies (reference in-plane positions) coloured by out-of-plane displacement.

    Eroded elements are drawn red; the clamp aperture dashed. Default: first and last ply.
    """
    plt = _pyplot()
    f = result.final
    n_ply = int(f["node_ply"].max()) + 1
    if plies is None:
        plies = sorted({0, n_ply - 1})
    x_ref = f["node_reference_m"]
    w = f["node_displacement_m"][:, 2] * 1e3
    conn = f["quad_connectivity"]
    alive = f["quad_alive"].astype(bool)
    w_max = max(1e-6, float(np.max(np.abs(w))))
    fig, axes = plt.subplots(1, len(plies), figsize=(5.6 * len(plies) + 0.8, 5.2), squeeze=False)
    scene = result.loaded.scene
    clamp = scene.target.clamp
    s = result.summary
    for ax, k in zip(axes[0], plies):
        sel = f["quad_ply"] == k
        polys = x_ref[conn[sel]][:, :, :2] * 1e3
        colour = w[conn[sel]].mean(axis=1)
        live = alive[sel]
        pc = _displacement_collections(ax, polys, colour, live, w_max)
        if clamp is not None and clamp.kind == "circular":
            ax.add_patch(plt.Circle((0, 0), 0.5 * clamp.diameter_mm, fill=False, ls="--", color="0.4"))
        _plan_view(ax)
        ax.set_title(f"ply {k + 1}: {int(np.sum(~live))} eroded elements (red)")
    fig.colorbar(pc, ax=axes[0].tolist(), label="out-of-plane displacement (mm)", shrink=0.85)
    fig.suptitle(f"{scene.name}: {s['impact_velocity_m_s']:.0f} m/s -> {s['residual_velocity_m_s']:.0f} m/s, "
                 f"{s['outcome']}, state at {s['decision_time_s'] * 1e6:.1f} us", fontsize=10)
    return _save(fig, plt, path)


def history_plot(result, path: str | Path) -> Path:
    """Energy accounts, projectile velocity and impact-point deflection versus time."""
    plt = _pyplot()
    h = result.history
    t = h["time_s"] * 1e6
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.6))
    n_ply = sum(1 for k in h if k.startswith("energy/ply_") and k.endswith("/kinetic_J"))
    e0 = h["energy/initial_J"][0]
    ax1.plot(t, e0 - h["energy/projectile/kinetic_J"], label="projectile kinetic energy lost", color="k", lw=2)
    for k in range(n_ply):
        ax1.plot(t, h[f"energy/ply_{k + 1}/kinetic_J"], label=f"ply {k + 1} kinetic")
        ax1.plot(t, h[f"energy/ply_{k + 1}/internal_J"], label=f"ply {k + 1} internal")
    ax1.plot(t, h["energy/hourglass_J"], label="hourglass", ls=":")
    ax1.plot(t, h["energy/contact_J"], label="contact + friction", ls=":")
    ax1.plot(t, h["energy/eroded_J"], label="eroded", ls="--")
    ax1.set_xlabel("time (us)")
    ax1.set_ylabel("energy (J)")
    ax1.legend(fontsize=8, ncol=2)
    ax1.set_title(f"where the energy goes (balance error max {result.summary['energy_balance_error'] * 100:.2f}%)")
    ax2.plot(t, h["projectile/velocity_m_s"][:, 2], color="C0")
    ax2.set_xlabel("time (us)")
    ax2.set_ylabel("projectile velocity along the shot line (m/s)", color="C0")
    ax3 = ax2.twinx()
    for k in range(n_ply):
        ax3.plot(t, h[f"impact_point/ply_{k + 1}/displacement_m"] * 1e3, color="C3", alpha=0.4 + 0.6 * (k + 1) / n_ply)
    ax3.set_ylabel("deflection on the shot line (mm, frozen once eroded)", color="C3")
    ax2.set_title("projectile and impact point")
    fig.tight_layout()
    return _save(fig, plt, path)


def yarn_damage_map(result, path: str | Path, plies: list[int] | None = None, zoom_mm: float | None = None) -> Path:
    """Yarn-level damage seen from the impact side, at the deformed in-plane positions (so yarn
    pull-in and slip show): warp blue, weft orange, broken yarns magenta, membrane (multi-scale
    corners) grey; eroded elements are
    gone (counted in the title). Yarns are drawn in depth order, so the one on top at a
    crossover shows."""
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Patch

    plt = _pyplot()
    f = result.final
    mesh = result.setup.mesh
    n_ply = int(f["node_ply"].max()) + 1
    if plies is None:
        plies = sorted({0, n_ply - 1})
    x_ref = f["node_reference_m"]
    z_now = (x_ref + f["node_displacement_m"])[:, 2]
    conn = f["quad_connectivity"]
    alive = f["quad_alive"].astype(bool)
    weft = (mesh.quad_axis[:, 1] > 0.5)
    fig, axes = plt.subplots(1, len(plies), figsize=(5.8 * len(plies), 5.6), squeeze=False)
    for ax, k in zip(axes[0], plies):
        sel = np.flatnonzero(f["quad_ply"] == k)
        broken = set(f["broken_yarns"][k]) if f.get("broken_yarns") else set()
        order = sel[np.argsort(-z_now[conn[sel]].mean(axis=1))]  # far side first, impact side on top
        colours = np.where(weft[order], "#fdae6b", "#6baed6").astype(object)
        colours[mesh.quad_yarn[order] < 0] = "#cccccc"  # multi-scale membrane corners
        if broken:
            colours[np.isin(mesh.quad_yarn[order], list(broken))] = "#e377c2"
        order, colours = order[alive[order]], colours[alive[order]]
        x_now = x_ref + f["node_displacement_m"]
        polys = x_now[conn[order]][:, :, :2] * 1e3
        ax.add_collection(PolyCollection(polys, facecolors=list(colours), edgecolors="none"))
        _plan_view(ax)
        if zoom_mm:
            ax.set_xlim(-zoom_mm, zoom_mm)
            ax.set_ylim(-zoom_mm, zoom_mm)
        ax.set_title(f"ply {k + 1}: {int(np.sum(~alive[sel]))} eroded elements, {len(broken)} broken yarns")
    handles = [Patch(color="#6baed6", label="warp"), Patch(color="#fdae6b", label="weft"),
               Patch(color="#e377c2", label="broken yarn")]
    if np.any(mesh.quad_yarn < 0):
        handles.append(Patch(color="#cccccc", label="membrane"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles))
    fig.subplots_adjust(bottom=0.17)
    s = result.summary
    fig.suptitle(f"{result.loaded.scene.name}: {s['impact_velocity_m_s']:.0f} m/s -> "
                 f"{s['residual_velocity_m_s']:.0f} m/s, {s['outcome']}", fontsize=10)
    return _save(fig, plt, path, dpi=120)


def profile_plot(result, path: str | Path) -> Path:
    """The last ply's warp (along x through the impact point) and weft (along y) cross-sections
    at the kept times (output.profile_times_us): out-of-plane displacement against position, mm."""
    plt = _pyplot()
    profiles = result.final["profiles"]
    n_ply = int(result.final["node_ply"].max()) + 1
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.4), sharey=True)
    colours = plt.cm.viridis(np.linspace(0.0, 0.9, len(profiles)))
    for ax, name in zip(axes, ("warp", "weft")):
        for (t, p), c in zip(profiles, colours):
            ax.plot(p[name][:, 0] * 1e3, p[name][:, 1] * 1e3, color=c, lw=1.2, label=f"{t * 1e6:.0f} us")
        ax.set_xlabel(f"position along the {'warp (x)' if name == 'warp' else 'weft (y)'} (mm)")
        ax.set_title(f"ply {n_ply}: {name} cross-section through the impact point")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("out-of-plane displacement (mm, + along the shot)")
    axes[0].invert_yaxis()  # the shot goes down the page
    axes[1].legend(fontsize=8, title="time")
    s = result.summary
    fig.suptitle(f"{result.loaded.scene.name}: {s['impact_velocity_m_s']:.0f} m/s, {s['outcome']}", fontsize=10)
    fig.tight_layout()
    return _save(fig, plt, path)


def back_face_view(result, path: str | Path) -> Path:
    """The last ply (the back face) when its shot-line deflection peaked, up to the first output
    with erosion (result.final["peak_deflection"]; the final state if there is none): a top view with
    contour lines of the out-of-plane displacement (a woven ply's cone is a square pyramid, its
    contours squares with corners on the yarn directions) and a perspective view, over the
    square that holds the cone (|u_z| above 5 % of the largest) plus a margin."""
    import matplotlib.tri as mtri
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    plt = _pyplot()
    f = result.final
    last = int(f["node_ply"].max())
    sel = np.flatnonzero(f["quad_ply"] == last)
    peak = f.get("peak_deflection")
    if peak is not None:  # at most the first eroded elements were gone then: draw them all
        disp, when = peak["node_displacement_m"], f"at the peak shot-line deflection, {peak['time_s'] * 1e6:.1f} us"
        conn = f["quad_connectivity"][sel]
    else:
        disp, when = f["node_displacement_m"], f"final state, {result.summary['decision_time_s'] * 1e6:.1f} us"
        conn = f["quad_connectivity"][sel][f["quad_alive"].astype(bool)[sel]]
    x = (f["node_reference_m"] + disp) * 1e3
    w = disp[:, 2] * 1e3
    used = np.unique(conn)
    w_max = max(1e-6, float(np.max(np.abs(w[used]))))
    cone = used[np.abs(w[used]) > 0.05 * w_max]
    reach = 1.25 * float(np.max(np.abs(x[cone, :2]))) if cone.size else float(np.max(np.abs(x[used, :2])))
    conn = conn[np.all(np.abs(x[conn].mean(axis=1)[:, :2]) < reach, axis=1)]
    fig = plt.figure(figsize=(13, 5.6))
    # top view: both triangles of each quad (degenerate ones, the multi-scale triangles' fourth
    # corner, dropped), filled contours and lines
    tri = np.concatenate([conn[:, [0, 1, 2]], conn[:, [0, 2, 3]]])
    p = x[tri][:, :, :2]
    area = 0.5 * np.abs((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
                        - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    tri = tri[area > 1e-9]
    triang = mtri.Triangulation(x[:, 0], x[:, 1], tri)
    ax = fig.add_subplot(1, 2, 1)
    levels = np.linspace(0.0, w_max, 11)
    filled = ax.tricontourf(triang, np.abs(w), levels=levels, cmap="viridis")
    ax.tricontour(triang, np.abs(w), levels=levels[1:-1], colors="k", linewidths=0.5)
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    _plan_view(ax)
    ax.set_title(f"ply {last + 1} (back face): |u_z|, contours every {w_max / 10:.2f} mm")
    fig.colorbar(filled, ax=ax, label="out-of-plane displacement (mm)", shrink=0.85)
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    polys = x[conn].copy()
    polys[:, :, 2] = -polys[:, :, 2]  # the bulge downwards, the way the shot goes
    colour = plt.cm.viridis(np.clip(np.abs(w[conn]).mean(axis=1) / w_max, 0.0, 1.0))
    ax3.add_collection3d(Poly3DCollection(polys, facecolors=colour, edgecolors="none"))
    ax3.set_xlim(-reach, reach)
    ax3.set_ylim(-reach, reach)
    ax3.set_zlim(-1.05 * w_max, 0.05 * w_max)
    ax3.set_box_aspect((1.0, 1.0, 0.5))
    ax3.view_init(elev=-32, azim=-60)  # from behind the target: the bulge comes at the viewer
    ax3.set_xlabel("x, warp (mm)")
    ax3.set_ylabel("y, weft (mm)")
    ax3.set_zlabel("-u_z (mm)")
    s = result.summary
    fig.suptitle(f"{result.loaded.scene.name}: {s['impact_velocity_m_s']:.0f} m/s, {s['outcome']}; back face "
                 f"{when}: largest deflection {w_max:.2f} mm", fontsize=10)
    return _save(fig, plt, path, dpi=110)


def write_images(out_dir: str | Path, result) -> list[Path]:
    """All images of a run into ``out_dir``."""
    out = Path(out_dir)
    images = [displacement_map(result, out / "displacement.png"), history_plot(result, out / "history.png"),
              back_face_view(result, out / "back_face.png")]
    if result.setup.mesh.quad_yarn is not None:
        images.append(yarn_damage_map(result, out / "yarn_damage.png"))
        reach = 2.0 * result.setup.projectile.radius * 1e3
        images.append(yarn_damage_map(result, out / "yarn_damage_zoom.png", zoom_mm=reach))
    if result.final.get("profiles"):
        images.append(profile_plot(result, out / "profiles.png"))
    if "wave_front/ply_1/radius_m" in result.history:
        from .render_plies import write_ply_plots

        images += write_ply_plots(out, result)
    return images


def animation(result, frames: list, path: str | Path, fps: int = 8) -> Path:
    """Animated GIF of the out-of-plane displacement (top view, last ply) over ``frames``, a list
    of (time_s, node_displacement_m, quad_alive); eroded elements red."""
    import imageio.v2 as imageio

    plt = _pyplot()
    f = result.final
    x_ref = f["node_reference_m"]
    conn = f["quad_connectivity"]
    last = int(f["quad_ply"].max())
    sel = f["quad_ply"] == last
    polys = x_ref[conn[sel]][:, :, :2] * 1e3
    w_max = max(1e-6, max(float(np.abs(d[:, 2]).max()) for _, d, _ in frames) * 1e3)
    images = []
    for t, disp, alive in frames:
        fig, ax = plt.subplots(figsize=(5.6, 4.8))
        colour = disp[conn[sel]][:, :, 2].mean(axis=1) * 1e3
        live = alive[sel].astype(bool)
        pc = _displacement_collections(ax, polys, colour, live, w_max)
        _plan_view(ax)
        ax.set_title(f"ply {last + 1} at {t * 1e6:6.1f} us")
        fig.colorbar(pc, ax=ax, label="out-of-plane displacement (mm)")
        fig.tight_layout()
        fig.canvas.draw()
        images.append(np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy())
        plt.close(fig)
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.partial.gif")
    imageio.mimsave(tmp, images, duration=1.0 / fps, loop=0)
    os.replace(tmp, path)
    return path


def projectile_gallery(projectiles: dict, path: str | Path) -> Path:
    """Shaded surface meshes of projectiles side by side: {name: (HexMesh, mass kg)}."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    plt = _pyplot()
    n = len(projectiles)
    cols = min(n, 4)
    rows = -(-n // cols)
    fig = plt.figure(figsize=(3.2 * cols, 3.4 * rows))
    light = np.array([0.4, -0.6, 0.7])
    light /= np.linalg.norm(light)
    for k, (name, (mesh, mass)) in enumerate(projectiles.items()):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        faces = mesh.boundary_faces()
        quads = mesh.nodes[faces] * 1e3
        normal = np.cross(quads[:, 2] - quads[:, 0], quads[:, 3] - quads[:, 1])
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        shade = 0.35 + 0.65 * np.clip(normal @ light, 0.0, 1.0)
        colours = np.column_stack([0.55 * shade, 0.62 * shade, 0.75 * shade, np.ones(len(shade))])
        ax.add_collection3d(Poly3DCollection(quads, facecolors=colours, edgecolors=(0.1, 0.1, 0.1, 0.35),
                                             linewidths=0.3))
        lo, hi = mesh.nodes.min(axis=0) * 1e3, mesh.nodes.max(axis=0) * 1e3
        span = float(np.max(hi - lo)) / 2
        mid = (lo + hi) / 2
        for axis, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid):
            axis(c - span, c + span)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=18, azim=-60)
        ax.set_axis_off()
        d = 2 * float(np.max(np.hypot(mesh.nodes[:, 0], mesh.nodes[:, 1]))) * 1e3
        ax.set_title(f"{name}\n{d:.2f} mm, {mass * 1e3:.3g} g, {len(mesh.hexes)} hex", fontsize=9)
    fig.tight_layout()
    return _save(fig, plt, path)
