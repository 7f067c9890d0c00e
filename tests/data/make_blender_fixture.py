# make_blender_fixture.py: builds a small scene in Blender 3.4 (a cube, a UV
# sphere, a camera, a sun) and exports it as glTF, so that the glTF loader is
# tested on a file from Blender's own exporter (which converts Blender's Z-up
# to glTF's Y-up). The cube's material has no highlight (Specular 0) and the
# sphere's a tinted one (Specular 1, Specular Tint 1): the exporter writes both
# as KHR_materials_specular.
#
#   blender -b --factory-startup -noaudio --python tests/data/make_blender_fixture.py -- OUT.gltf
#
# The placements below are what tests/cpp/io/test_loaders.cpp expects after the
# axis conversion (Blender (x, y, z) -> glTF (x, z, -y)).
import math
import sys

import bpy

out = sys.argv[sys.argv.index("--") + 1]

bpy.ops.wm.read_factory_settings(use_empty=True)



def material(name, base_color, specular, specular_tint):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    bsdf = m.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = base_color
    bsdf.inputs["Specular"].default_value = specular
    bsdf.inputs["Specular Tint"].default_value = specular_tint
    return m


bpy.ops.mesh.primitive_cube_add(size=2.0, location=(0.0, 0.0, 1.0))
bpy.context.object.name = "Cube"
bpy.context.object.data.materials.append(material("Matte", (0.2, 0.4, 0.8, 1.0), 0.0, 0.0))
bpy.ops.mesh.primitive_uv_sphere_add(radius=0.75, segments=16, ring_count=8, location=(3.0, 0.0, 0.75))
bpy.context.object.name = "Sphere"
bpy.context.object.data.materials.append(material("Tinted", (0.8, 0.2, 0.1, 1.0), 1.0, 1.0))

bpy.ops.object.camera_add(location=(0.0, -10.0, 2.0), rotation=(math.radians(90.0), 0.0, 0.0))
camera = bpy.context.object
camera.name = "Camera"
camera.data.lens = 50.0
camera.data.sensor_fit = 'AUTO'
bpy.context.scene.camera = camera

# A sun pointing straight down, turned 45 degrees about X towards +Y.
bpy.ops.object.light_add(type='SUN', location=(0.0, 0.0, 5.0), rotation=(math.radians(45.0), 0.0, 0.0))
bpy.context.object.name = "Sun"
bpy.context.object.data.energy = 3.0

bpy.ops.export_scene.gltf(filepath=out, export_format='GLTF_SEPARATE', export_cameras=True,
                          export_lights=True)
