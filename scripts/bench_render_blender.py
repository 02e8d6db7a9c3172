# Blender Cycles renders of a dataset's stereo pairs, for the render benchmark (issue 10):
#   blender -b --factory-startup -noaudio --python scripts/bench_render_blender.py -- DATASET OUT [THREADS]
# DATASET is the output of `stepover dataset` (each pair's truth.json holds its resolved scene);
# both eyes of every pair are rebuilt in Blender and rendered with Cycles on the CPU, THREADS
# threads (default 2), the scene's spp as samples, 1 bounce, no denoiser, no adaptive sampling,
# images only (no passes). Geometry, camera (focal length, pose, baseline), sun (direction,
# irradiance, angular diameter, colour), ambient (a uniform world) and colours follow the scene;
# textures are stand-ins of similar cost (a procedural noise or checker node per material),
# not the same patterns. Prints one line per eye and at the end
#   BLENDER_RENDER_SECONDS <seconds spent in render calls> PAIRS <n> SCENE_SETUP_SECONDS <s>
# (scripts/bench.sh parses it). Writes OUT/<pair>_{left,right}.png.
import json
import math
import os
import sys
import time

import bpy
from mathutils import Matrix, Vector

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
if len(argv) < 2:
    sys.stderr.write("usage: blender -b --python bench_render_blender.py -- DATASET OUT [THREADS]\n")
    sys.exit(2)
dataset, out = argv[0], argv[1]
threads = int(argv[2]) if len(argv) > 2 else 2
os.makedirs(out, exist_ok=True)
pairs = sorted(d for d in os.listdir(dataset) if os.path.isfile(os.path.join(dataset, d, "truth.json")))
if not pairs:
    sys.stderr.write("%s: no pair folders with truth.json\n" % dataset)
    sys.exit(2)


def material(name, spec):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    nt = m.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    outn = nt.nodes.new("ShaderNodeOutputMaterial")
    bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
    nt.links.new(bsdf.outputs["BSDF"], outn.inputs["Surface"])
    col = spec.get("color", [0.5, 0.5, 0.5])
    tex = spec.get("texture", {})
    ttype = tex.get("type", "none")
    if ttype == "none":
        bsdf.inputs["Color"].default_value = (col[0], col[1], col[2], 1)
        return m
    # colour * (1 - c/2 + c * pattern), pattern in [0, 1]
    scale = max(float(tex.get("scale", 0.1)), 1e-4)
    c = float(tex.get("contrast", 0.5))
    coord = nt.nodes.new("ShaderNodeTexCoord")
    if ttype in ("checker", "tiles"):
        pat = nt.nodes.new("ShaderNodeTexChecker")
        pat.inputs["Color1"].default_value = (1, 1, 1, 1)
        pat.inputs["Color2"].default_value = (0, 0, 0, 1)
        pat.inputs["Scale"].default_value = 2.0 / scale
    else:
        pat = nt.nodes.new("ShaderNodeTexNoise")
        pat.inputs["Scale"].default_value = 1.0 / scale
        pat.inputs["Detail"].default_value = 5.0
    nt.links.new(coord.outputs["Object"], pat.inputs["Vector"])
    ramp = nt.nodes.new("ShaderNodeMapRange")
    ramp.inputs["To Min"].default_value = 1 - c / 2
    ramp.inputs["To Max"].default_value = 1 + c / 2
    nt.links.new(pat.outputs["Fac"], ramp.inputs["Value"])
    mix = nt.nodes.new("ShaderNodeVectorMath")
    mix.operation = "SCALE"
    mix.inputs[0].default_value = (col[0], col[1], col[2])
    nt.links.new(ramp.outputs["Result"], mix.inputs["Scale"])
    nt.links.new(mix.outputs["Vector"], bsdf.inputs["Color"])
    return m


def box_object(name, size, centre, yaw_deg, mat):
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=centre)
    o = bpy.context.active_object
    o.name = name
    o.scale = size
    bpy.ops.object.transform_apply(location=False, rotation=False, scale=True)
    o.rotation_euler = (0, 0, math.radians(yaw_deg))
    o.data.materials.append(mat)
    return o


def camera_matrix(cam, offset):
    yaw, pitch, roll = (math.radians(cam.get(k, 0.0)) for k in ("yaw", "pitch", "roll"))
    fwd = Vector((math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), -math.sin(pitch)))
    right = Vector((math.sin(yaw), -math.cos(yaw), 0.0))
    down = fwd.cross(right)
    # roll about the optical axis
    r2 = right * math.cos(roll) + down * math.sin(roll)
    d2 = down * math.cos(roll) - right * math.sin(roll)
    pos = Vector(cam["position"]) + r2 * offset
    up = -d2
    back = -fwd
    m = Matrix(((r2.x, up.x, back.x, pos.x), (r2.y, up.y, back.y, pos.y), (r2.z, up.z, back.z, pos.z), (0, 0, 0, 1)))
    return m


def build(scene_json):
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
    for m in list(bpy.data.materials):
        bpy.data.materials.remove(m)
    sc = bpy.context.scene
    sc.render.engine = "CYCLES"
    sc.cycles.device = "CPU"
    sc.cycles.samples = int(scene_json.get("render", {}).get("spp", 4))
    sc.cycles.use_denoising = False
    sc.cycles.use_adaptive_sampling = False
    sc.cycles.max_bounces = 1
    sc.cycles.diffuse_bounces = 1
    sc.cycles.glossy_bounces = 0
    sc.cycles.transmission_bounces = 0
    sc.cycles.volume_bounces = 0
    sc.cycles.transparent_max_bounces = 0
    sc.render.threads_mode = "FIXED"
    sc.render.threads = threads
    cam = scene_json["camera"]
    sc.render.resolution_x = int(cam["width"])
    sc.render.resolution_y = int(cam["height"])
    sc.render.resolution_percentage = 100
    sc.render.image_settings.file_format = "PNG"
    sc.view_settings.view_transform = "Standard"
    fl = scene_json["floor"]
    fsize = fl.get("size", [6.0, 6.0])
    fc = fl.get("center", [0.0, 0.0])
    bpy.ops.mesh.primitive_plane_add(size=1.0, location=(fc[0], fc[1], 0.0))
    floor = bpy.context.active_object
    floor.scale = (fsize[0], fsize[1], 1)
    bpy.ops.object.transform_apply(location=False, rotation=False, scale=True)  # texture coordinates in metres
    floor.data.materials.append(material("floor", fl.get("material", {})))
    for i, b in enumerate(scene_json.get("boxes", [])):
        s = b["size"]
        box_object("box%d" % i, s, (b["position"][0], b["position"][1], s[2] / 2), b.get("yaw", 0.0),
                   material("box%d" % i, b.get("material", {})))
    camd = bpy.data.cameras.new("cam")
    camd.sensor_fit = "HORIZONTAL"
    camd.sensor_width = 36.0
    camd.lens = float(cam["fx"]) * 36.0 / float(cam["width"])
    camo = bpy.data.objects.new("cam", camd)
    sc.collection.objects.link(camo)
    sc.camera = camo
    lights = scene_json.get("lights", {})
    sun = lights.get("sun")
    if sun:
        ld = bpy.data.lights.new("sun", "SUN")
        ld.energy = float(sun.get("irradiance", 3.0))
        ld.angle = math.radians(float(sun.get("angular_diameter", 0.5)))
        ld.color = sun.get("color", [1, 1, 1])
        lo = bpy.data.objects.new("sun", ld)
        sc.collection.objects.link(lo)
        az, el = math.radians(sun["azimuth"]), math.radians(sun["elevation"])
        to_sun = Vector((math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)))
        lo.rotation_euler = to_sun.to_track_quat("Z", "Y").to_euler()
    amb = lights.get("ambient", {})
    world = bpy.data.worlds.new("w") if sc.world is None else sc.world
    sc.world = world
    world.use_nodes = True
    bg = world.node_tree.nodes.get("Background")
    r = float(amb.get("radiance", 0.0))
    c = amb.get("color", [1, 1, 1])
    bg.inputs["Color"].default_value = (c[0] * r, c[1] * r, c[2] * r, 1)
    bg.inputs["Strength"].default_value = 1.0
    return sc, camo, cam


render_s = 0.0
setup_s = 0.0
for p in pairs:
    t0 = time.time()
    with open(os.path.join(dataset, p, "truth.json")) as f:
        scene_json = json.load(f)["scene"]
    sc, camo, cam = build(scene_json)
    setup_s += time.time() - t0
    for eye, offset in (("left", 0.0), ("right", float(cam["baseline"]))):
        camo.matrix_world = camera_matrix(cam, offset)
        sc.render.filepath = os.path.join(out, "%s_%s.png" % (p, eye))
        t = time.time()
        bpy.ops.render.render(write_still=True)
        dt = time.time() - t
        render_s += dt
        print("blender %s %s %.3f s" % (p, eye, dt))
print("BLENDER_RENDER_SECONDS %.3f PAIRS %d SCENE_SETUP_SECONDS %.3f" % (render_s, len(pairs), setup_s))
