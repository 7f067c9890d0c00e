"""Opens a toonkit AOV EXR in Blender 3.4 and checks that Blender sees it as
a multilayer image with toonkit's channels as passes.

    blender -b --factory-startup -noaudio --python exr_in_blender.py -- AOVS.exr
"""
import sys

import bpy

path = sys.argv[sys.argv.index("--") + 1]
image = bpy.data.images.load(path)
problems = []
# Blender's compositor lists the passes of a multilayer EXR on an Image node.
scene = bpy.context.scene
scene.use_nodes = True
node = scene.node_tree.nodes.new("CompositorNodeImage")
node.image = image
outputs = {o.name for o in node.outputs}
if image.type != "MULTILAYER":
    problems.append(f"type {image.type}, expected MULTILAYER")
# Blender shows the unlayered channels as passes of its first layer, Z as
# "Depth" and A as "Alpha"; id.* and edges.* are layers of their own.
for wanted in ("Depth", "Alpha", "N", "Nv", "albedo", "uv"):
    if wanted not in outputs:
        problems.append(f"no '{wanted}' pass among {sorted(outputs)}")
if problems:
    print("EXR-IN-BLENDER FAILED: " + "; ".join(problems))
    sys.exit(1)
print(f"EXR-IN-BLENDER OK: {image.type}, passes {sorted(outputs)}")
