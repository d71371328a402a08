"""3-D views of a run rendered offscreen by Taichi's own renderer (GGUI), from the simulation's fields.

:class:`RunView` follows one run: the run loop attaches it to the model and state
(:meth:`RunView.attach`), it renders an animation frame from the fields at each mesh frame
(:meth:`RunView.capture`, with ``output.frames``) and, at the end, the still images
(:meth:`RunView.finish`): ``damage_3d.png`` (an oblique view of the last ply from behind, damage
mechanism colours, the projectile drawn) and ``damage_first_last.png`` (the first and the last
ply side by side, like the source's damage-pattern figures), plus ``damage_3d_stress.png`` (the
maximum principal stress fringe) and ``damage_3d_deflection.png`` (out-of-plane displacement).

The vertex, colour and index buffers are Taichi fields filled by kernels straight from
``state.node_disp`` and the element data (4 vertices a quad, so each quad keeps its own colour;
an eroded quad collapses to a point); GGUI draws them on the device it runs on: natively on a
GPU, through Mesa's software Vulkan driver (lavapipe: Debian's ``mesa-vulkan-drivers`` and
``libvulkan1``) on a CPU. The projection is orthographic, so a length parallel to the image plane
has one scale anywhere in the picture: the scale bar is exact. Labels, colour bars, the legend
and the scale bar are drawn around the rendered picture with matplotlib.

Without a Vulkan device the run notes it and the matplotlib views of render.py stand in
(:func:`vulkan_problem`; ``TAICHIFAB_NO_VULKAN=1`` forces that path). Positions are m in the
fields of the run and mm in the view.
"""


import os
import time
from pathlib import Path

import numpy as np

from .damage_colours import PROJECTILE_COLOUR, mechanism_quad_colours

_PROBLEM: list = []  # the cached answer of vulkan_problem (one window try a process)


def vulkan_problem() -> str | None:
    """Why no offscreen GGUI window can be opened here (None: it can). Needs Taichi initialised."""
    if os.environ.get("TAICHIFAB_NO_VULKAN"):
        return "TAICHIFAB_NO_VULKAN is set"
    if not _PROBLEM:
        from .backend import ti

        try:
            had_ini = Path("imgui.ini").exists()
            window = ti.ui.Window("taichifab probe", (16, 16), show_window=False, vsync=False)
            window.destroy()
            if not had_ini:
                Path("imgui.ini").unlink(missing_ok=True)
            _PROBLEM.append(None)
        except Exception as exc:  # no Vulkan loader or device: GGUI raises RuntimeError
            _PROBLEM.append(f"no Vulkan device for the offscreen 3-D view ({str(exc).strip()[:120]}); install "
                            "mesa-vulkan-drivers and libvulkan1 (Debian) or run on a GPU")
    return _PROBLEM[0]


class FieldView:
    """The GGUI buffers of one model, filled from its fields: fabric quads as 4 vertices and 2
    triangles each, ordered by ply (:attr:`ply_triangles` gives each ply's index range); the
    projectile's boundary faces (a meshed one) or its centre (an analytic one, drawn as a sphere
    or as a cylinder mesh)."""

    def __init__(self, model, state, size: tuple[int, int]):
        from .backend import ti

        self.model, self.state, self.size = model, state, size
        mesh = model.mesh
        e = max(model.quad_count, 1)
        order = np.argsort(mesh.quad_ply, kind="stable").astype(np.int32)  # quads by ply
        self.quad_order = ti.field(ti.i32, shape=e)
        self.quad_order.from_numpy(order if order.size else np.zeros(1, np.int32))
        self.vertices = ti.Vector.field(3, ti.f32, shape=4 * e)
        self.normals = ti.Vector.field(3, ti.f32, shape=4 * e)
        self.colours = ti.Vector.field(3, ti.f32, shape=4 * e)
        self.quad_colour = ti.Vector.field(3, ti.f32, shape=e)
        self.quad_value = ti.field(ti.f32, shape=e)
        corners = np.arange(4 * e, dtype=np.int32).reshape(-1, 4)
        self.indices = ti.field(ti.i32, shape=6 * e)
        self.indices.from_numpy(np.column_stack([corners[:, [0, 1, 2]], corners[:, [0, 2, 3]]]).ravel())
        counts = np.bincount(mesh.quad_ply, minlength=model.ply_count)
        starts = np.concatenate([[0], np.cumsum(counts)])
        self.ply_triangles = [(int(6 * starts[k]), int(6 * counts[k])) for k in range(model.ply_count)]
        self.lut = ti.Vector.field(3, ti.f32, shape=256)
        self._projectile(ti)

    def _projectile(self, ti) -> None:
        m = self.model
        self.projectile_kind = "none"
        faces = np.asarray(m.solid_faces)
        if len(faces):
            self.projectile_kind = "mesh"
            tri = np.column_stack([faces[:, [0, 1, 2]], faces[:, [0, 2, 3]]]).reshape(-1, 3)
            self.solid_nodes = ti.field(ti.i32, shape=tri.size)
            self.solid_nodes.from_numpy(tri.ravel().astype(np.int32))
            self.solid_vertices = ti.Vector.field(3, ti.f32, shape=tri.size)
            self.solid_normals = ti.Vector.field(3, ti.f32, shape=tri.size)
        elif getattr(m, "projectile_shape", None) is not None:
            shape = m.projectile_shape
            self.projectile_kind = "sphere" if shape.kind.name == "SPHERE" else "cylinder"
            self.centre = ti.Vector.field(3, ti.f32, shape=1)
            self.sphere_radius = float(shape.radius)
            if self.projectile_kind == "cylinder":
                local = _cylinder_triangles(shape.radius, shape.half_length)
                self.cylinder_local = ti.Vector.field(3, ti.f32, shape=len(local))
                self.cylinder_local.from_numpy(local.astype(np.float32))
                self.solid_vertices = ti.Vector.field(3, ti.f32, shape=len(local))
                self.solid_normals = ti.Vector.field(3, ti.f32, shape=len(local))

    def fill(self, origin_m: np.ndarray, with_projectile: bool = True) -> None:
        """Positions (mm, about origin_m) and colours (from quad_colour) from the fields."""
        fill_fabric(self.model, self.state, self, origin_m.astype(np.float32))
        if not with_projectile:
            return
        o = origin_m.astype(np.float32)
        if self.projectile_kind == "mesh":
            fill_solid(self.model, self.state, self, o)
        elif self.projectile_kind in ("sphere", "cylinder"):
            fill_centre(self.state, self, o)
            if self.projectile_kind == "cylinder":
                fill_cylinder(self)

    def set_fringe(self, mode: str, lut: np.ndarray) -> tuple[float, float]:
        """Per-quad colours of a fringe mode from the fields ('stress': the maximum principal
        stress at the element centre, GPa; 'deflection': the quad's mean out-of-plane
        displacement, mm), through the colour table lut (256, 3); returns the (low, high) range
        mapped (the live quads' 1st and 99th percentile, so one shattered element does not
        wash the picture out)."""
        from .backend import ti  # noqa: F401  (the kernels below are Taichi's)

        if mode == "stress":
            principal_stress_gpa(self.model, self.state, self.model.quads, self)
        else:
            deflection_mm(self.model, self.state, self)
        values = self.quad_value.to_numpy()[:self.model.quad_count]
        alive = self.state.quad_alive.to_numpy()[:self.model.quad_count].astype(bool)
        live = values[alive] if alive.any() else values
        lo, hi = (float(np.percentile(live, 1)), float(np.percentile(live, 99))) if live.size else (0.0, 1.0)
        if mode == "stress":
            lo = min(lo, 0.0)
        if hi <= lo:
            hi = lo + 1e-6
        self.lut.from_numpy(lut.astype(np.float32))
        map_values(self, lo, hi)
        return lo, hi


def _cylinder_triangles(radius: float, half_length: float, n: int = 48) -> np.ndarray:
    """(3 T, 3) vertices, m, of a closed cylinder along z about the origin (triangle soup)."""
    a = np.linspace(0.0, 2.0 * np.pi, n + 1)
    ring = np.column_stack([radius * np.cos(a), radius * np.sin(a)])
    tris = []
    for i in range(n):
        p0, p1 = ring[i], ring[i + 1]
        lo0, lo1 = [*p0, -half_length], [*p1, -half_length]
        hi0, hi1 = [*p0, half_length], [*p1, half_length]
        tris += [lo0, lo1, hi1, lo0, hi1, hi0, [0, 0, -half_length], lo1, lo0, [0, 0, half_length], hi0, hi1]
    return np.asarray(tris, dtype=float)


def _kernels():
    """The Taichi kernels, defined once Taichi is imported (module import stays Taichi-free)."""
    from .backend import ti
    from .failure import max_principal_stress_2d

    @ti.kernel
    def fill_fabric(model: ti.template(), state: ti.template(), view: ti.template(), origin: ti.types.vector(3, ti.f32)):
        for slot in range(model.quad_count):
            i_e = view.quad_order[slot]
            conn = model.quads.conn[i_e]
            alive = state.quad_alive[i_e]
            x0 = ti.cast(model.node_ref[conn[0]] + state.node_disp[conn[0]], ti.f32)
            x1 = ti.cast(model.node_ref[conn[1]] + state.node_disp[conn[1]], ti.f32)
            x2 = ti.cast(model.node_ref[conn[2]] + state.node_disp[conn[2]], ti.f32)
            x3 = ti.cast(model.node_ref[conn[3]] + state.node_disp[conn[3]], ti.f32)
            # one normal a quad (flat shading), from its diagonals: also right for a triangle (x3 = x2)
            n = (x2 - x0).cross(x3 - x1)
            n = n / ti.max(n.norm(), 1e-30)
            for c in ti.static(range(4)):
                x = x0
                if c == 1:
                    x = x1
                elif c == 2:
                    x = x2
                elif c == 3:
                    x = x3
                if alive == 0:
                    x = x0  # an eroded quad collapses to a point: nothing drawn
                view.vertices[4 * slot + c] = (x - origin) * 1e3
                view.normals[4 * slot + c] = n
                view.colours[4 * slot + c] = view.quad_colour[i_e]

    @ti.kernel
    def fill_solid(model: ti.template(), state: ti.template(), view: ti.template(), origin: ti.types.vector(3, ti.f32)):
        for t in range(view.solid_nodes.shape[0] // 3):
            for c in ti.static(range(3)):
                n = view.solid_nodes[3 * t + c]
                view.solid_vertices[3 * t + c] = (ti.cast(model.node_ref[n] + state.node_disp[n], ti.f32) - origin) * 1e3
        for t in range(view.solid_nodes.shape[0] // 3):
            flat_normal(view, t)

    @ti.func
    def flat_normal(view: ti.template(), t):
        a, b, c = view.solid_vertices[3 * t], view.solid_vertices[3 * t + 1], view.solid_vertices[3 * t + 2]
        n = (b - a).cross(c - a)
        n = n / ti.max(n.norm(), 1e-30)
        for k in ti.static(range(3)):
            view.solid_normals[3 * t + k] = n

    @ti.kernel
    def fill_centre(state: ti.template(), view: ti.template(), origin: ti.types.vector(3, ti.f32)):
        view.centre[0] = (ti.cast(state.projectile_pos[None], ti.f32) - origin) * 1e3

    @ti.kernel
    def fill_cylinder(view: ti.template()):
        for i in range(view.cylinder_local.shape[0]):
            view.solid_vertices[i] = view.centre[0] + view.cylinder_local[i] * 1e3
        for t in range(view.cylinder_local.shape[0] // 3):
            flat_normal(view, t)

    @ti.kernel
    def principal_stress_gpa(model: ti.template(), state: ti.template(), quads: ti.template(), view: ti.template()):
        for i_e in range(quads.count):
            value = 0.0
            if state.quad_alive[i_e]:
                conn = quads.conn[i_e]
                frame = quads.frame[i_e]
                b = quads.dndx[i_e]
                e1 = ti.Vector([frame[0, 0], frame[1, 0], frame[2, 0]])
                e2 = ti.Vector([frame[0, 1], frame[1, 1], frame[2, 1]])
                p = e1 + (state.node_disp[conn[0]] * b[0, 0] + state.node_disp[conn[1]] * b[1, 0]
                          + state.node_disp[conn[2]] * b[2, 0] + state.node_disp[conn[3]] * b[3, 0])
                q = e2 + (state.node_disp[conn[0]] * b[0, 1] + state.node_disp[conn[1]] * b[1, 1]
                          + state.node_disp[conn[2]] * b[2, 1] + state.node_disp[conn[3]] * b[3, 1])
                la, lb = p.norm(), q.norm()
                gam = p.dot(q) / (la * lb)
                i_m = quads.material[i_e]
                sig_a, sig_b, tau, _w = quads.materials.point_stress(quads.materials, i_m, la - 1.0, lb - 1.0, gam)
                value = ti.cast(max_principal_stress_2d(sig_a, sig_b, tau) * 1e-9, ti.f32)
            view.quad_value[i_e] = value

    @ti.kernel
    def deflection_mm(model: ti.template(), state: ti.template(), view: ti.template()):
        for i_e in range(model.quad_count):
            conn = model.quads.conn[i_e]
            w = 0.0
            for c in ti.static(range(4)):
                w += state.node_disp[conn[c]][2]
            view.quad_value[i_e] = ti.cast(0.25e3 * w, ti.f32)

    @ti.kernel
    def map_values(view: ti.template(), lo: ti.f32, hi: ti.f32):
        for i_e in range(view.quad_value.shape[0]):
            t = ti.min(ti.max((view.quad_value[i_e] - lo) / (hi - lo), 0.0), 1.0)
            view.quad_colour[i_e] = view.lut[ti.cast(t * 255.0, ti.i32)]

    return dict(fill_fabric=fill_fabric, fill_solid=fill_solid, fill_centre=fill_centre, fill_cylinder=fill_cylinder,
                principal_stress_gpa=principal_stress_gpa, deflection_mm=deflection_mm, map_values=map_values)


_KERNELS: dict = {}


def _kernel(name):
    def call(*args):
        if not _KERNELS:
            _KERNELS.update(_kernels())
        return _KERNELS[name](*args)
    return call


fill_fabric, fill_solid, fill_centre, fill_cylinder = (_kernel(n) for n in ("fill_fabric", "fill_solid", "fill_centre",
                                                                            "fill_cylinder"))
principal_stress_gpa, deflection_mm, map_values = (_kernel(n) for n in ("principal_stress_gpa", "deflection_mm",
                                                                        "map_values"))


class Camera:
    """An orthographic view: from a direction (unit vector from the target to the eye), looking at
    a centre (mm, view coordinates), showing half_height_mm above and below it."""

    def __init__(self, direction, centre_mm, half_height_mm: float, up=(0.0, 0.0, 1.0)):
        self.direction = np.asarray(direction, float) / np.linalg.norm(direction)
        self.centre = np.asarray(centre_mm, float)
        self.half_height = float(half_height_mm)
        self.up = np.asarray(up, float)

    def apply(self, ti_camera, aspect: float) -> None:
        from .backend import ti

        eye = self.centre + 10.0 * max(self.half_height, 1.0) * self.direction
        ti_camera.projection_mode(ti.ui.ProjectionMode.Orthogonal)
        ti_camera.position(*eye)
        ti_camera.lookat(*self.centre)
        ti_camera.up(*self.up)
        h = self.half_height
        ti_camera.left(-h * aspect)
        ti_camera.right(h * aspect)
        ti_camera.bottom(-h)
        ti_camera.top(h)
        ti_camera.z_near(0.01 * h)
        ti_camera.z_far(100.0 * h)


class Renderer:
    """One offscreen GGUI window of ``size`` (width, height) px and the FieldView it draws."""

    def __init__(self, model, state, size: tuple[int, int]):
        from .backend import ti

        self.ti = ti
        self.size = (int(size[0]), int(size[1]))
        self._imgui_ini = Path("imgui.ini")  # GGUI's ImGui leaves its settings in the working directory
        self._had_imgui_ini = self._imgui_ini.exists()
        self.window = ti.ui.Window("taichifab", self.size, show_window=False, vsync=False)
        self.canvas = self.window.get_canvas()
        self.scene = self.window.get_scene()
        self.camera = ti.ui.Camera()
        self.view = FieldView(model, state, self.size)

    def draw(self, camera: Camera, plies: list[int], projectile: bool = True) -> np.ndarray:
        """Render the given plies (and the projectile) with the current vertex buffers; (H, W, 3)
        uint8 RGB."""
        v = self.view
        camera.apply(self.camera, self.size[0] / self.size[1])
        self.scene.set_camera(self.camera)
        self.scene.ambient_light((0.45, 0.45, 0.45))
        eye = camera.centre + 10.0 * camera.half_height * camera.direction
        self.scene.point_light(pos=tuple(eye + np.array([0.3, 0.6, 0.2]) * 10.0 * camera.half_height),
                               color=(0.75, 0.75, 0.75))
        for k in plies:
            offset, count = v.ply_triangles[k]
            if count:
                self.scene.mesh(v.vertices, indices=v.indices, normals=v.normals, per_vertex_color=v.colours,
                                two_sided=True, index_offset=offset, index_count=count)
        if projectile:
            if v.projectile_kind in ("mesh", "cylinder"):
                self.scene.mesh(v.solid_vertices, normals=v.solid_normals, color=PROJECTILE_COLOUR, two_sided=True)
            elif v.projectile_kind == "sphere":
                self.scene.particles(v.centre, radius=v.sphere_radius * 1e3, color=PROJECTILE_COLOUR)
        self.canvas.set_background_color((1.0, 1.0, 1.0))
        self.canvas.scene(self.scene)
        img = self.window.get_image_buffer_as_numpy()  # (W, H, 4) floats: x along the first axis, top row first
        return (np.clip(np.transpose(img[:, :, :3], (1, 0, 2)), 0.0, 1.0) * 255).astype(np.uint8)

    def close(self) -> None:
        """Destroy the window; remove the imgui.ini it wrote, unless one was there before."""
        self.window.destroy()
        if not self._had_imgui_ini:
            self._imgui_ini.unlink(missing_ok=True)


# --------------------------------------------------------------------------- the run's views


BEHIND = (0.45, -0.75, 1.0)
"""Eye direction of damage_3d.png: behind the target (+z, the side the projectile exits), from
below and to the right of the shot line, about 40 degrees off the ply normal."""

PLAN_BEHIND = (0.0, -0.12, 1.0)
"""Eye direction of damage_first_last.png: nearly along the shot line from behind (a plan view,
tilted 7 degrees so the bulge reads)."""


def is_blank(image: np.ndarray, background: int = 255, tolerance: int = 8) -> bool:
    """True when an (H, W, 3) uint8 render holds nothing but the white background (every channel
    within ``tolerance`` of ``background``): a view that drew no fabric at all."""
    return bool(np.all(np.abs(image.astype(np.int16) - background) <= tolerance))


def view_extent_mm(final: dict, mesh, ply: int, projectile_radius_m: float) -> float:
    """Half height of a view of a ply, mm: the reach of its out-of-plane displacement (nodes above
    5 % of the largest) or of its eroded elements, times 1.3, at least 4 projectile radii, at
    most the ply's own half size."""
    x, u = final["node_reference_m"], final["node_displacement_m"]
    in_ply = final["node_ply"] == ply
    r = np.hypot(x[in_ply, 0], x[in_ply, 1])
    w = np.abs(u[in_ply, 2])
    reach = float(np.max(r[w > 0.05 * w.max()])) if w.size and w.max() > 0 else 0.0
    eroded = final["eroded_elements"]
    if len(eroded):
        q = eroded[final["quad_ply"][eroded] == ply]
        if len(q):
            reach = max(reach, float(np.max(np.hypot(*x[mesh.quad_conn[q]].mean(axis=1)[:, :2].T))))
    size = float(np.max(r)) if r.size else 0.0
    return 1e3 * min(max(1.3 * reach, 4.0 * projectile_radius_m), max(size, 4.0 * projectile_radius_m))


class RunView:
    """The 3-D views of one run (module docstring). out_dir: where the PNGs (and the animation) go;
    size (width, height) px; animate: render a frame at each mesh frame of the run."""

    def __init__(self, out_dir, size=(1600, 1000), animate: bool = False):
        self.out = Path(out_dir)
        self.size = tuple(size)
        self.animate = animate
        self.renderer: Renderer | None = None
        self.frames: list = []  # (time s, RGB) of the animation
        self.notes: list[str] = []
        self.images: list[Path] = []
        self.seconds: dict = {}  # image name -> render seconds
        self._model = self._state = None

    def attach(self, model, state) -> None:
        """Called by the run loop once the fields exist."""
        self._model, self._state = model, state

    def _open(self) -> Renderer | None:
        if self.renderer is None and not self.notes:
            problem = vulkan_problem()
            if problem:
                self.notes.append(f"3-D views not drawn: {problem}; the matplotlib damage views stand in")
                return None
            self.renderer = Renderer(self._model, self._state, self.size)
        return self.renderer

    def capture(self, t: float) -> None:
        """One animation frame at time t, s: every ply and the projectile, deflection fringe."""
        if not self.animate or self._open() is None:
            return
        r = self.renderer
        from matplotlib import colormaps

        lut = colormaps["viridis"](np.linspace(0, 1, 256))[:, :3]
        r.view.set_fringe("deflection", lut)
        centre = _stack_centre(self._model)
        r.view.fill(centre)
        half = self._animation_half_height_mm()
        image = r.draw(Camera((1.0, -0.35, 0.35), np.zeros(3), half), list(range(self._model.ply_count)))
        self.frames.append((t, image))

    def _animation_half_height_mm(self) -> float:
        m = self._model
        x = m.mesh.node_position
        return 1e3 * 0.45 * float(np.ptp(x[:, 0])) if len(x) else 10.0

    def finish(self, result) -> list[Path]:
        """The still images (and the animation) of the finished run, from the fields."""
        if self._model is None or self._model.quad_count == 0:
            return []
        if self._open() is None:
            self.images += _fallback_images(self.out, result)
            return self.images
        m, r = self._model, self.renderer
        f = result.final
        last = m.ply_count - 1
        radius = float(getattr(result.setup.projectile, "radius", 2.5e-3))
        centre = _stack_centre(m)
        mech = mechanism_quad_colours(m.mesh, f.get("mechanisms", {}))
        from matplotlib import colormaps

        half_last = 1.3 * view_extent_mm(f, m.mesh, last, radius)  # margins for the title and the legend
        shot = _shot_point_mm(result, centre, last)
        still = {}
        t0 = time.perf_counter()
        r.view.quad_colour.from_numpy(mech)
        r.view.fill(centre)
        still["damage_3d.png"] = (r.draw(Camera(BEHIND, shot, half_last), [last]), "mechanism", last, None, half_last)
        self.seconds["damage_3d.png"] = time.perf_counter() - t0
        for mode, cmap, name in (("stress", "inferno", "damage_3d_stress.png"),
                                 ("deflection", "viridis", "damage_3d_deflection.png")):
            t0 = time.perf_counter()
            rng = r.view.set_fringe(mode, colormaps[cmap](np.linspace(0, 1, 256))[:, :3])
            r.view.fill(centre)
            still[name] = (r.draw(Camera(BEHIND, shot, half_last), [last]), mode, last, (cmap, rng), half_last)
            self.seconds[name] = time.perf_counter() - t0
        t0 = time.perf_counter()
        r.view.quad_colour.from_numpy(mech)
        r.view.fill(centre)
        panels = []
        plies = sorted({0, last})
        for k in plies:
            # two panels show the centre half of each picture's width: 1.25 x the half height
            # then spans the ply's +-half across (1.6 aspect)
            half = 1.15 * view_extent_mm(f, m.mesh, k, radius) * (1.25 if len(plies) > 1 else 1.0)
            panels.append((k, r.draw(Camera(PLAN_BEHIND, _shot_point_mm(result, centre, k), half, up=(0, 1, 0)),
                                     [k], projectile=False), half))
            if is_blank(panels[-1][1]):
                self.notes.append(f"damage_first_last.png: the panel of ply {k + 1} drew nothing (all background): "
                                  "a rendering fault, not the fabric; seen in 5 of 66 quick-study runs, not reproduced")
        self.seconds["damage_first_last.png"] = time.perf_counter() - t0
        from .render3d_figures import first_last_figure, still_figure

        for name, (image, mode, ply, fringe, half) in still.items():
            self.images.append(still_figure(self.out / name, image, result, mode, ply, fringe, half))
        self.images.append(first_last_figure(self.out / "damage_first_last.png", panels, result, self.size))
        if self.frames:
            from .render3d_figures import write_animation

            self.images += write_animation(self.out, self.frames, result)
        r.close()
        self.renderer = None
        return self.images


def _stack_centre(model) -> np.ndarray:
    """The view origin, m: the middle of the fabric's reference box (keeps f32 mm coordinates small)."""
    x = model.mesh.node_position
    return 0.5 * (x.min(axis=0) + x.max(axis=0)) if len(x) else np.zeros(3)


def _shot_point_mm(result, origin_m: np.ndarray, ply: int) -> np.ndarray:
    """Where the shot line crosses the ply's mid-plane, mm about origin_m (the view's centre)."""
    from .damage import footprints

    mesh, setup = result.setup.mesh, result.setup
    fp = footprints(mesh, ply + 1, np.asarray(setup.projectile_start, float), np.asarray(setup.projectile_velocity, float),
                    0.0)
    z = float(np.mean(mesh.node_position[mesh.node_ply == ply, 2]))
    xy = fp[ply][0]
    return (np.array([xy[0], xy[1], z]) - origin_m) * 1e3


def _fallback_images(out: Path, result) -> list[Path]:
    """Without Vulkan: damage_first_last.png as a matplotlib plan view in mechanism colours."""
    from .render3d_figures import first_last_fallback

    return [first_last_fallback(out / "damage_first_last.png", result)]
