"""The model as a Mitsuba 3 scene, and irradiance measured in it: the reference.

The same scene that radiosity solves, built from the .poly, .sc and .circuit
for one light circuit at level 1:

- geometry: every polygon triangulated (walklib/geom/triangulate.py), one mesh per
  surface, in a local frame: metres, centred on the model
  (local = (world - origin) * meters_per_unit), so far-from-origin models
  keep their precision in Mitsuba's single-precision arithmetic;
- materials: a 'twosided' BSDF of two 'diffuse' ones, the front with the
  surface's reflectance, the back with its back reflectance (black when the
  surface is not two-sided); transmittance is not modelled (counted): exact
  for exterior glazing, whose transmitted light leaves the building, an
  approximation for glass between rooms; surfaces that let everything
  through (transmittance 1: unglazed openings drawn as faces) are left out,
  so their openings are holes;
- emitters, with the RGB power of walklib/lighting/emitters.py (lumens * color /
  Y(color), so its luminance is the emitter's lumens):
  area: the emitter's polygons as one mesh with an 'area' emitter of
  radiance lumens * color / (pi * area in m^2) on the front side;
  point: 'point' of intensity lumens * color / (4 pi);
  spot: 'spot' with beam_width = hotspot / 2 and cutoff_angle = falloff / 2
  (Mitsuba's falloff is linear in angle between them where radiosity's is
  a power of cosines; the exponent is not modelled), scaled so that the
  cone carries the emitter's lumens;
  ies (a photometric table, point or spot): Mitsuba 3 has no photometric
  web, so a delta-position emitter of our own (`_photometric_class`, a
  Python subclass of mi.Emitter) whose intensity towards each direction
  is the table's, read by walklib/lighting/photometry.py in the emitter's
  frame (its direction and length_axis), scaled to its lumens and colour
  as radiosity scales it. It is sampled by next-event estimation (the
  path integrator's emitter sampling and ours), which is all a delta
  light takes; it cannot be hit, and it emits no rays of its own (no
  light or particle tracing). Its luminous opening is a point here
  (counted where the table has one: radiosity spreads its rays over it);
  distant: skipped (counted);
  sky and sun (walklib/lighting/daylight.py): the sky and its ground as the
  scene's environment, a 'constant' emitter where it is uniform over the
  whole sphere (a uniform sky over a ground of reflectance 1), else an
  'envmap' of the luminance the daylight emitters send from each direction;
  the sun as a 'directional' emitter of its direct normal illuminance.
  Mitsuba's environment lights the outside too, which ours leaves dark
  (daylight enters ours through the apertures only): the two agree inside
  where no lit exterior surface reflects into an opening.

Irradiance at a point p on a surface with normal n is estimated as

    E = < f_direct > + pi < L(p, w) - L_e(first hit) >,

with next-event estimation of all emitters (area and delta) for the direct
part, and cosine-weighted directions w traced with Mitsuba's 'path'
integrator for the rest (the emission of the first surface hit is removed,
since the direct part already counts it). One direct sample and one path
are paired per sample, so the standard error comes from the sample variance.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from formats import circuit, jsonl, poly, sc
from walklib.lighting import daylight, emitters, photometry
from walklib.geom.polygon import polygon_area
from walklib.geom.triangulate import triangulate

VARIANTS = ("scalar_rgb",)
ENVMAP_HEIGHT = 512       # rows of the environment map of a non-uniform sky (0.35 degrees)


def use_variant(variant: str):
    """Import mitsuba with the given variant set; return the module."""
    import mitsuba as mi
    if mi.variant() != variant:
        mi.set_variant(variant)
    return mi


@dataclass
class Measurement:
    """Irradiance at n points, per channel.

    irradiance : (n, 3) float, lm/m^2 (lx)
    stderr     : (n, 3) float, standard error of the mean
    """

    irradiance: np.ndarray
    stderr: np.ndarray


def _mesh(mi, name: str, vertices: np.ndarray, faces: np.ndarray, bsdf, emitter=None):
    """A Mitsuba mesh of (v, 3) local vertices and (f, 3) triangles."""
    import drjit as dr
    props = mi.Properties()
    props["bsdf"] = bsdf
    if emitter is not None:
        props["emitter"] = emitter
    mesh = mi.Mesh(name, int(len(vertices)), int(len(faces)), props=props,
                   has_vertex_normals=False, has_vertex_texcoords=False)
    params = mi.traverse(mesh)
    params["vertex_positions"] = dr.scalar.ArrayXf(vertices.astype(np.float32).ravel())
    params["faces"] = dr.scalar.ArrayXu(faces.astype(np.uint32).ravel())
    params.update()
    return mesh


def _rgb(value) -> dict:
    return {"type": "rgb", "value": [float(x) for x in value]}


def spot_flux_per_intensity(mi, beam_deg: float, cutoff_deg: float, steps: int = 2048) -> float:
    """Flux of a Mitsuba 'spot' of unit intensity: 2 pi int f(theta) sin theta dtheta.

    The falloff f is read from Mitsuba's own emitter (its direct illumination
    at unit distance), so the scaling holds whatever curve it uses.
    """
    spot = mi.load_dict({"type": "spot", "intensity": _rgb([1.0, 1.0, 1.0]),
                         "beam_width": beam_deg, "cutoff_angle": cutoff_deg})
    theta = (np.arange(steps) + 0.5) * math.radians(cutoff_deg) / steps
    falloff = np.empty(steps)
    for i, t in enumerate(theta):
        # The spot looks down +z from the origin: a point at angle t, distance 1
        it = mi.Interaction3f()
        it.p = mi.Point3f(math.sin(t), 0.0, math.cos(t))
        _, value = spot.sample_direction(it, mi.Point2f(0.5, 0.5))
        falloff[i] = value[0]
    return float(2.0 * math.pi * np.sum(falloff * np.sin(theta)) * math.radians(cutoff_deg) / steps)


_PHOTOMETRIC_CLASSES: dict = {}


def _photometric_class(mi):
    """The Mitsuba emitter class of a photometric point light (one per variant):
    PhotometricLight(position (3,) local metres, frame (3, 3) rows L W N, table,
    per_candela (3,) RGB power per candela of the table)."""
    variant = mi.variant()
    if variant in _PHOTOMETRIC_CLASSES:
        return _PHOTOMETRIC_CLASSES[variant]

    class PhotometricLight(mi.Emitter):
        def __init__(self, position, frame, table, per_candela):
            mi.Emitter.__init__(self, mi.Properties())
            self.m_flags = mi.EmitterFlags.DeltaPosition
            self.position = np.asarray(position, dtype=np.float64)
            self.frame, self.table = np.asarray(frame, dtype=np.float64), table
            self.per_candela = np.asarray(per_candela, dtype=np.float64)

        def intensity(self, d_world: np.ndarray) -> np.ndarray:
            """(3,) RGB intensity towards the unit world direction d_world."""
            local = self.frame @ d_world
            theta = math.degrees(math.acos(max(-1.0, min(1.0, float(local[2])))))
            phi = math.degrees(math.atan2(float(local[1]), float(local[0])))
            cd = photometry.intensity(np.array([theta]), np.array([phi]), self.table)[0]
            return cd * self.per_candela

        def sample_direction(self, it, sample, active=True):
            to_light = self.position - np.array(it.p, dtype=np.float64)
            dist = float(np.linalg.norm(to_light))
            ds = mi.DirectionSample3f()
            ds.p = mi.Point3f(*self.position)
            ds.n = mi.Normal3f(0.0, 0.0, 0.0)
            ds.uv = mi.Point2f(0.0, 0.0)
            ds.time = it.time
            ds.pdf = 1.0
            ds.delta = True
            if dist <= 0.0:
                ds.d, ds.dist = mi.Vector3f(0.0, 0.0, 1.0), 0.0
                return ds, mi.Color3f(0.0)
            ds.d, ds.dist = mi.Vector3f(*(to_light / dist)), dist
            value = self.intensity(-to_light / dist) / (dist * dist)
            return ds, mi.Color3f(*value)

        def pdf_direction(self, it, ds, active=True):
            return 0.0

        def eval_direction(self, it, ds, active=True):
            to_light = self.position - np.array(it.p, dtype=np.float64)
            dist = float(np.linalg.norm(to_light))
            if dist <= 0.0:
                return mi.Color3f(0.0)
            return mi.Color3f(*(self.intensity(-to_light / dist) / (dist * dist)))

        def eval(self, si, active=True):
            return mi.Color3f(0.0)

        def sample_ray(self, time, sample1, sample2, sample3, active=True):
            raise NotImplementedError("photometric reference lights send no rays of their "
                                      "own (next-event estimation only)")

        def bbox(self):
            return mi.ScalarBoundingBox3f(mi.ScalarPoint3f(*self.position))

        def traverse(self, callback):
            pass

        def parameters_changed(self, keys):
            pass

        def to_string(self):
            return f"PhotometricLight[position={self.position.tolist()}]"

    _PHOTOMETRIC_CLASSES[variant] = PhotometricLight
    return PhotometricLight


class ReferenceScene:
    """One circuit of a model as a Mitsuba scene, ready to measure irradiance.

    counts : non-fatal approximations made while building, by kind
    """

    def __init__(self, pf: poly.PolyFile, scf: sc.ScFile, cf: circuit.CircuitFile,
                 circuit_id: int, variant: str = "scalar_rgb", max_depth: int = -1):
        self.mi = mi = use_variant(variant)
        self.meters_per_unit = jsonl.UNITS_M.get(pf.units, 1.0)
        points = pf.all_vertices()
        self.origin = 0.5 * (points.min(axis=0) + points.max(axis=0)) if len(points) \
            else np.zeros(3)
        self.counts: dict[str, int] = {}
        surfaces = scf.by_name()
        lights = cf.emitters_of(circuit_id)
        by_id = {p.id: p for p in pf.polygons}
        # Pull this circuit's area emitters out of their surfaces' meshes
        emitting = {i for e in lights if e.type == "area" for i in (e.polygons or [])}
        scene: dict = {"type": "scene"}
        groups: dict[str, list[poly.Polygon]] = {}
        for p in pf.polygons:
            if all(t >= 1.0 for t in surfaces[p.surface].transmittance):
                self._count("polygons that let everything through (left out: holes)")
            elif p.id not in emitting:
                groups.setdefault(p.surface, []).append(p)
        for k, (name, members) in enumerate(sorted(groups.items())):
            mesh = self._polygons_mesh(f"surface{k}", members, surfaces[name])
            if mesh is not None:
                scene[f"surface{k}"] = mesh
        # Add the circuit's lights
        for e in lights:
            key = f"emitter{e.id}"
            if e.type == "area":
                members = [by_id[i] for i in e.polygons or [] if i in by_id]
                area_m2 = sum(polygon_area(p.vertices) for p in members) * \
                    self.meters_per_unit ** 2
                if not members or area_m2 <= 0:
                    self._count("area emitters with no area (skipped)")
                    continue
                radiance = emitters.rgb_power(e.lumens, e.color) / (math.pi * area_m2)
                emitter = mi.load_dict({"type": "area", "radiance": _rgb(radiance)})
                mesh = self._polygons_mesh(key, members, surfaces[members[0].surface], emitter)
                if mesh is not None:
                    scene[key] = mesh
            elif e.type in emitters.POINT_KINDS and e.distribution.get("kind") == "ies":
                scene[key] = self._photometric(e)
            elif e.type == "point":
                intensity = emitters.rgb_power(e.lumens, e.color) / (4 * math.pi)
                scene[key] = {"type": "point", "position": self._local(e.position).tolist(),
                              "intensity": _rgb(intensity)}
            elif e.type == "spot":
                scene[key] = self._spot(e)
            elif e.type in daylight.KINDS:
                beam = daylight.sun_beam(e)
                if beam is not None:
                    scene[key] = {"type": "directional", "direction": (-beam[0]).tolist(),
                                  "irradiance": _rgb(emitters.rgb_power(beam[1], e.color))}
            else:
                self._count(f"{e.type} emitters (not modelled)")
        environment = self._environment([e for e in lights if e.type in daylight.KINDS])
        if environment is not None:
            scene["environment"] = environment
        self.scene = mi.load_dict(scene)
        self.integrator = mi.load_dict({"type": "path", "max_depth": max_depth})
        extent = (points.max(axis=0) - points.min(axis=0)) if len(points) else np.ones(3)
        self.offset = 1e-6 * float(np.linalg.norm(extent)) * self.meters_per_unit

    def _count(self, what: str) -> None:
        self.counts[what] = self.counts.get(what, 0) + 1

    def _local(self, p_world) -> np.ndarray:
        return (np.asarray(p_world, dtype=np.float64) - self.origin) * self.meters_per_unit

    def _polygons_mesh(self, name: str, members: list[poly.Polygon], surface: sc.Surface,
                       emitter=None):
        """The polygons of one surface (or one emitter) as one two-sided diffuse mesh."""
        mi = self.mi
        vertices, faces, base = [], [], 0
        for p in members:
            tris = triangulate(p.vertices)
            if len(tris):
                vertices.append(self._local(p.vertices))
                faces.append(tris + base)
                base += len(p.vertices)
        if not faces:
            return None
        if any(surface.transmittance):
            self._count("meshes of transmitting surfaces (treated as opaque)")
        back = surface.back_reflectance if surface.two_sided else [0.0, 0.0, 0.0]
        bsdf = mi.load_dict({"type": "twosided",
                             "front": {"type": "diffuse", "reflectance": _rgb(surface.reflectance)},
                             "back": {"type": "diffuse", "reflectance": _rgb(back)}})
        return _mesh(mi, name, np.concatenate(vertices), np.concatenate(faces), bsdf, emitter)

    def _environment(self, sunlit: list[circuit.Emitter]) -> dict | None:
        """The sky and ground of daylight emitters as one Mitsuba environment emitter
        (None where they send nothing: no sky, a black ground).

        Mitsuba's envmap has +Y up: to_world turns it to our +Z up. A pixel
        holds the summed luminance the emitters send from the direction of
        its centre (Mitsuba's map: u = atan2(x, -z) / 2 pi, v = acos(y) / pi).
        """
        if not sunlit:
            return None
        rows = ENVMAP_HEIGHT
        v = (np.arange(rows) + 0.5) / rows * math.pi
        u = (np.arange(2 * rows) + 0.5) / (2 * rows) * 2.0 * math.pi
        theta, phi = np.meshgrid(v, u, indexing="ij")
        local = np.stack([np.sin(theta) * np.sin(phi), np.cos(theta),
                          -np.sin(theta) * np.cos(phi)], axis=-1).reshape(-1, 3)
        world_from_env = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
        dirs = local @ world_from_env.T
        rgb = sum(daylight.diffuse_luminance(e, dirs)[:, None] *
                  emitters.rgb_power(1.0, e.color)[None] for e in sunlit)
        if not np.any(rgb):
            return None
        if np.allclose(rgb, rgb[0], rtol=1e-12, atol=0.0):
            return {"type": "constant", "radiance": _rgb(rgb[0])}
        to_world = self.mi.ScalarTransform4f(np.block([[world_from_env, np.zeros((3, 1))],
                                                       [np.zeros((1, 3)), np.ones((1, 1))]]))
        bitmap = self.mi.Bitmap(rgb.reshape(rows, 2 * rows, 3).astype(np.float32))
        return {"type": "envmap", "bitmap": bitmap, "to_world": to_world}

    def _photometric(self, e: circuit.Emitter):
        """A photometric point emitter as an instance of `_photometric_class`."""
        table = e.distribution["candela"]
        if photometry.opening(table)[1] != "point":
            self._count("photometric emitters' luminous openings (a point here)")
        total = photometry.flux(table)
        per_candela = emitters.rgb_power(e.lumens, e.color) / total if total > 0 \
            else np.zeros(3)
        return _photometric_class(self.mi)(self._local(e.position), photometry.emitter_frame(e),
                                           table, per_candela)

    def _spot(self, e: circuit.Emitter) -> dict:
        """A Mitsuba spot carrying the emitter's lumens in its cone."""
        mi = self.mi
        cutoff = 0.5 * float(e.distribution.get("falloff", 90.0))
        beam = min(0.5 * float(e.distribution.get("hotspot", 2 * cutoff)), cutoff)
        power = emitters.rgb_power(e.lumens, e.color)
        intensity = power / spot_flux_per_intensity(mi, beam, cutoff)
        p_light = self._local(e.position)
        direction = np.asarray(e.direction if e.direction is not None else [0.0, 0.0, -1.0])
        up = [0.0, 1.0, 0.0] if abs(direction[2]) > 0.9 else [0.0, 0.0, 1.0]
        to_world = mi.ScalarTransform4f().look_at(origin=p_light.tolist(),
                                                  target=(p_light + direction).tolist(), up=up)
        return {"type": "spot", "to_world": to_world, "intensity": _rgb(intensity),
                "beam_width": beam, "cutoff_angle": cutoff}

    def irradiance(self, points: np.ndarray, normals: np.ndarray, spp: int,
                   seed: int = 0) -> Measurement:
        """Irradiance on the side facing `normals` at world `points`.

        points, normals : (n, 3) float, world units and unit vectors
        """
        mi = self.mi
        n = len(points)
        mean, stderr = np.zeros((n, 3)), np.zeros((n, 3))
        sampler = mi.load_dict({"type": "independent"})
        for i in range(n):
            normal = np.asarray(normals[i], dtype=np.float64)
            # Set up the receiving point just off its surface
            it = mi.Interaction3f()
            it.p = mi.Point3f(*(self._local(points[i]) + self.offset * normal))
            it.n = mi.Normal3f(*normal)
            it.t = 0.0
            frame = mi.Frame3f(it.n)
            sampler.seed((seed * 1_000_003 + i) % (1 << 32))
            samples = np.zeros((spp, 3))
            for s in range(spp):
                # Direct: one next-event sample of all the circuit's emitters
                ds, weight = self.scene.sample_emitter_direction(it, sampler.next_2d(), True)
                direct = np.array(weight) * max(0.0, float(np.dot(normal, np.array(ds.d))))
                # Indirect: one cosine-weighted path, less the emission it starts on
                ray = it.spawn_ray(frame.to_world(mi.warp.square_to_cosine_hemisphere(
                    sampler.next_2d())))
                radiance, _, _ = self.integrator.sample(self.scene, sampler, ray)
                si = self.scene.ray_intersect(ray)
                # (a ray that meets nothing has the environment, if any, for emitter)
                if si.emitter(self.scene) is not None:
                    radiance = radiance - si.emitter(self.scene).eval(si)
                samples[s] = direct + math.pi * np.array(radiance)
            mean[i] = samples.mean(axis=0)
            stderr[i] = samples.std(axis=0, ddof=1) / math.sqrt(spp) if spp > 1 else np.inf
        return Measurement(np.maximum(mean, 0.0), stderr)
