#!/usr/bin/env python3
"""Writes assets/scenes/colonnade.gltf and colonnade.toml: a colonnade at sunset, two rows
of pillars under beams on a stone floor, the low sun raking through the gaps, three lamps
hung in the aisle (two light the fog, one does not). glTF 2.0 with the buffer embedded as
a data URI; the pillars are one unit cube placed by node transforms.

    python3 tools/make_colonnade.py        (standard library only)
"""
import base64
import math, json, os, struct

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "assets", "scenes")

def cube():
    p = [(x, y, z) for x in (-0.5, 0.5) for y in (0.0, 1.0) for z in (-0.5, 0.5)]
    # faces as quads of corner indices (x, y, z bits: x*4 + y*2 + z), wound outward
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    idx = []
    for a, b, c, d in quads:
        idx += [a, b, c, a, c, d]
    return p, idx

def quad(size):
    h = size / 2
    return [(-h, 0.0, -h), (-h, 0.0, h), (h, 0.0, h), (h, 0.0, -h)], [0, 1, 2, 0, 2, 3]

blob = bytearray()
views, accessors, meshes = [], [], []

def add_mesh(name, positions, indices, material):
    global blob
    pos_off = len(blob)
    for v in positions:
        blob += struct.pack("<3f", *v)
    views.append({"buffer": 0, "byteOffset": pos_off, "byteLength": len(positions) * 12, "target": 34962})
    accessors.append({
        "bufferView": len(views) - 1, "componentType": 5126, "count": len(positions), "type": "VEC3",
        "min": [min(v[i] for v in positions) for i in range(3)],
        "max": [max(v[i] for v in positions) for i in range(3)],
    })
    idx_off = len(blob)
    for i in indices:
        blob += struct.pack("<H", i)
    while len(blob) % 4:
        blob += b"\0"
    views.append({"buffer": 0, "byteOffset": idx_off, "byteLength": len(indices) * 2, "target": 34963})
    accessors.append({"bufferView": len(views) - 1, "componentType": 5123, "count": len(indices), "type": "SCALAR"})
    meshes.append({"name": name, "primitives": [{
        "attributes": {"POSITION": len(accessors) - 2}, "indices": len(accessors) - 1, "material": material, "mode": 4}]})
    return len(meshes) - 1

materials = [
    {"name": "stone", "pbrMetallicRoughness": {"baseColorFactor": [0.62, 0.56, 0.46, 1.0], "metallicFactor": 0.0}},
    {"name": "floor", "pbrMetallicRoughness": {"baseColorFactor": [0.33, 0.31, 0.28, 1.0], "metallicFactor": 0.0}},
]
cube_mesh = add_mesh("unit cube", *cube(), 0)
floor_mesh = add_mesh("floor", *quad(120.0), 1)

nodes = [{"name": "floor", "mesh": floor_mesh}]
for row, x in (("west", -4.0), ("east", 4.0)):
    for k in range(7):
        z = -4.0 - 5.0 * k
        nodes.append({"name": f"pillar {row} {k}", "mesh": cube_mesh, "translation": [x, 0.0, z], "scale": [1.0, 7.0, 1.0]})
    nodes.append({"name": f"beam {row}", "mesh": cube_mesh, "translation": [x, 7.0, -19.0], "scale": [1.4, 1.0, 33.0]})
# A back wall with a doorway's worth of gap: two slabs.
for side, x in (("left", -6.0), ("right", 6.0)):
    nodes.append({"name": f"back wall {side}", "mesh": cube_mesh, "translation": [x, 0.0, -40.0], "scale": [9.0, 9.0, 1.0]})

lights = [
    {"name": "amber lamp", "type": "point", "color": [1.0, 0.55, 0.2], "intensity": 60.0, "range": 14.0},
    {"name": "rose lamp", "type": "point", "color": [1.0, 0.35, 0.45], "intensity": 45.0, "range": 14.0},
    {"name": "surface-only lamp", "type": "point", "color": [0.4, 0.6, 1.0], "intensity": 40.0, "range": 10.0},
]
for i, (z, flag) in enumerate(((-9.0, True), (-21.0, True), (-31.0, False))):
    node = {"name": lights[i]["name"], "translation": [0.0, 4.5, z], "extensions": {"KHR_lights_punctual": {"light": i}}}
    if flag:
        node["extras"] = {"brume": {"atmosphere": True}}
    nodes.append(node)

# The viewer at the aisle's mouth, looking down it and a little up (a glTF camera looks down
# its node's -Z): colonnade.toml takes it with `camera = true`.
pitch = math.atan2(3.2 - 1.8, 33.0)
cameras = [{"name": "aisle", "type": "perspective", "perspective": {"yfov": math.radians(60.0), "znear": 0.05, "aspectRatio": 16.0 / 9.0}}]
nodes.append({"name": "viewer", "camera": 0, "translation": [0.0, 1.8, 3.0], "rotation": [math.sin(pitch / 2), 0.0, 0.0, math.cos(pitch / 2)]})

doc = {
    "asset": {"version": "2.0", "generator": "brume tools/make_colonnade.py"},
    "cameras": cameras,
    "extensionsUsed": ["KHR_lights_punctual"],
    "extensions": {"KHR_lights_punctual": {"lights": lights}},
    "scene": 0,
    "scenes": [{"name": "colonnade", "nodes": list(range(len(nodes)))}],
    "nodes": nodes,
    "meshes": meshes,
    "materials": materials,
    "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(blob)).decode()}],
    "bufferViews": views,
    "accessors": accessors,
}
with open(os.path.join(OUT, "colonnade.gltf"), "w") as f:
    json.dump(doc, f, indent=1)
    f.write("\n")

toml = """# A colonnade at sunset (geometry and lamps in colonnade.gltf, made by
# tools/make_colonnade.py): the low sun rakes through the gaps between the pillars, two of
# the three lamps in the aisle light the fog.
format = 1

[camera]   # position, look_at and fov_y_deg are overridden by the glTF camera below
position = [0.0, 1.8, 3.0]
look_at = [0.0, 3.2, -30.0]
fov_y_deg = 60.0
width = 640
height = 360

[fog]
resolution = [160, 90, 64]
far = 80.0

[medium]
scattering = [0.03, 0.03, 0.03]
absorption = [0.006, 0.006, 0.006]
anisotropy = 0.55
bounds = { min = [-40.0, -1.0, -60.0], max = [40.0, 20.0, 10.0] }

[sun]
direction_to_sun = [0.93, 0.24, -0.28]
illuminance = [5.0, 3.3, 1.6]

[ambient]
radiance = [0.03, 0.025, 0.03]

[[mesh]]
path = "colonnade.gltf"
camera = true   # the view is the file's camera ("aisle"); [camera] gives the size
"""
with open(os.path.join(OUT, "colonnade.toml"), "w") as f:
    f.write(toml)
print("wrote assets/scenes/colonnade.gltf and colonnade.toml")
