#!/usr/bin/env python3
"""Writes assets/scenes/night_street.obj and night_street.toml: a night street of coloured
lamps in fog. Two rows of house blocks of varied height (OBJ, triangulated), lamp posts,
a street and pavements; ten lamps in the TOML, eight of them lighting the fog; no sun, a
faint blue night sky.

    python3 tools/make_night_street.py        (standard library only)
"""
import os, random

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "assets", "scenes")
random.seed(7)
verts, faces = [], []

def box(x0, y0, z0, x1, y1, z1):
    base = len(verts) + 1
    for x in (x0, x1):
        for y in (y0, y1):
            for z in (z0, z1):
                verts.append((x, y, z))
    # corner index = x*4 + y*2 + z; quads wound outward
    for a, b, c, d in ((0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)):
        faces.append((base + a, base + b, base + c))
        faces.append((base + a, base + c, base + d))

box(-30, -0.2, -90, 30, 0.0, 10)            # street and pavements
for side in (-1, 1):
    x_in = 5.5 * side
    z = 4.0
    while z > -85:
        depth = random.uniform(6, 11)
        height = random.uniform(6, 16)
        x0, x1 = sorted((x_in, x_in + 9 * side))
        box(x0, 0.0, z - depth, x1, height, z - 0.4)
        z -= depth
lamp_z = [-6, -14, -22, -30, -38]
for side in (-1, 1):
    for z in lamp_z:
        x = 4.3 * side
        box(x - 0.08, 0.0, z - 0.08, x + 0.08, 4.2, z + 0.08)  # post
        box(x - 0.05, 4.1, z - 0.05, x - 0.6 * side, 4.2, z + 0.05)  # arm

with open(os.path.join(OUT, "night_street.obj"), "w") as f:
    f.write("# A night street (tools/make_night_street.py)\n")
    for v in verts:
        f.write("v %.3f %.3f %.3f\n" % v)
    for t in faces:
        f.write("f %d %d %d\n" % t)

colours = [(40, 14, 4), (6, 16, 40), (12, 40, 14), (36, 8, 30), (40, 28, 6)]
lights = []
for i, z in enumerate(lamp_z):
    for side in (-1, 1):
        c = colours[(i + (side > 0)) % len(colours)]
        flagged = not (i == 4 and side > 0) and not (i == 2 and side < 0)
        lights.append(f"""[[light]]
kind = "point"
position = [{3.8 * side:.2f}, 4.0, {z:.1f}]
intensity = [{c[0]}.0, {c[1]}.0, {c[2]}.0]
range = 12.0
atmosphere = {"true" if flagged else "false"}
""")
toml = """# A night street of coloured lamps in fog (geometry in night_street.obj, made by
# tools/make_night_street.py). Eight of the ten lamps light the fog; two light only the
# street.
format = 1

[camera]
position = [0.6, 1.7, 4.0]
look_at = [-0.3, 3.0, -40.0]
fov_y_deg = 55.0
width = 640
height = 360

[fog]
resolution = [160, 90, 64]
far = 70.0

[medium]
scattering = [0.05, 0.05, 0.05]
absorption = [0.008, 0.008, 0.008]
anisotropy = 0.45
height_falloff = 0.06

[ambient]
radiance = [0.004, 0.006, 0.014]

[[mesh]]
path = "night_street.obj"
albedo = [0.4, 0.38, 0.36]

""" + "\n".join(lights)
with open(os.path.join(OUT, "night_street.toml"), "w") as f:
    f.write(toml)
print("wrote assets/scenes/night_street.obj and night_street.toml")
