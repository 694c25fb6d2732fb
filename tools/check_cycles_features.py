"""glTF features against Blender's Cycles: vertex colours (COLOR_0), KHR_texture_transform,
KHR_materials_emissive_strength, KHR_materials_unlit and a second texture coordinate set, each renderer converged (Cycles runs in its own Python,
tools/cycles_render.py, through Blender's glTF importer).

The model, written here as a .glb (trimesh writes the cards, this script adds what trimesh
cannot to its JSON): four upright 1 x 1 cards on fsgl's ground, left to right

- "vertex colours": a white pbr card whose corners' COLOR_0 are red, green, blue and white
  (linear, multiplying the base colour);
- "transform": a 4 x 4 checker base colour texture through KHR_texture_transform (offset
  (0.25, 0.1), rotation 0.4 rad, scale (1.5, 2));
- "emissive": a dark card emitting (1, 0.5, 0.2) x KHR_materials_emissive_strength 4;
- "unlit": KHR_materials_unlit of base colour (0.3, 0.6, 0.9), shown as it is;
- "texCoord 1": the checker through TEXCOORD_1 (texCoord 1), the card's TEXCOORD_0 turned a
  quarter (which swaps the checker's colours: a texture read with set 0 shows),

under --env (default assets/env/clear_sky.exr at the default scene's scale 0.3). fsgl:
`reference`, box pixel filter; Cycles: direct light, box filter. Printed: relative MSE and
mean ratio over the interior pixels and over each card; OUT/features.png shows fsgl | Cycles.

    python tools/check_cycles_features.py --blender-python bpy-venv/bin/python [--spp 1024] [--size 192]
"""

from __future__ import annotations

import argparse
import json
import struct
import sys
from pathlib import Path

import numpy as np

from fsgl.renderer import Renderer

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_cycles import card_check_arguments, card_scene, cycles_card_render, interior, print_regions  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from gltf_files import glb_bytes  # noqa: E402

CARDS = ("vertex colours", "transform", "emissive", "unlit", "texCoord 1")
CORNER_COLOURS = np.array([[1.0, 0.1, 0.1, 1.0], [0.1, 1.0, 0.1, 1.0], [0.1, 0.1, 1.0, 1.0], [1.0, 1.0, 1.0, 1.0]],
                          np.float32)
TEXTURE_TRANSFORM = {"offset": [0.25, 0.1], "rotation": 0.4, "scale": [1.5, 2.0]}
EMISSIVE_FACTOR, EMISSIVE_STRENGTH = [1.0, 0.5, 0.2], 4.0
UPRIGHT_UVS = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], np.float32)  # glTF's: v down


def write_cards(path: Path) -> None:
    """The three cards as a .glb: trimesh writes the meshes, materials and texture; the
    COLOR_0 accessor, the texture transform and the emissive strength go into its JSON."""
    import trimesh
    from PIL import Image
    from trimesh.visual.material import PBRMaterial

    cells = np.arange(64) * 4 // 64
    checker = np.where(((cells[:, None] + cells[None, :]) % 2 == 0)[..., None], [230, 200, 60], [40, 70, 160])
    materials = {
        "vertex colours": PBRMaterial(baseColorFactor=[255, 255, 255, 255], metallicFactor=0.0, roughnessFactor=0.8,
                                      doubleSided=True),
        "transform": PBRMaterial(baseColorTexture=Image.fromarray(checker.astype(np.uint8), "RGB"), metallicFactor=0.0,
                                 roughnessFactor=0.8, doubleSided=True),
        "emissive": PBRMaterial(baseColorFactor=[20, 20, 20, 255], metallicFactor=0.0, roughnessFactor=0.8,
                                emissiveFactor=EMISSIVE_FACTOR, doubleSided=True),
        "unlit": PBRMaterial(baseColorFactor=[77, 153, 230, 255], metallicFactor=0.0, roughnessFactor=0.8,
                             doubleSided=True),
        # roughness 0.7: trimesh would merge a material equal to the transform card's
        "texCoord 1": PBRMaterial(baseColorTexture=Image.fromarray(checker.astype(np.uint8), "RGB"), metallicFactor=0.0,
                                  roughnessFactor=0.7, doubleSided=True)}
    scene = trimesh.Scene()
    for k, name in enumerate(CARDS):
        x = 1.3 * (k - (len(CARDS) - 1) / 2)
        vertices = np.array([[x - 0.5, 0.0, 0.0], [x + 0.5, 0.0, 0.0], [x + 0.5, 1.0, 0.0], [x - 0.5, 1.0, 0.0]])
        uvs = np.array([[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]])  # trimesh's: v up
        if name == "texCoord 1":
            uvs = np.roll(uvs, 1, axis=0)  # set 0 turned a quarter; set 1 (_add_features) upright
        card = trimesh.Trimesh(vertices, [[0, 1, 2], [0, 2, 3]], process=False,
                               visual=trimesh.visual.TextureVisuals(uv=uvs, material=materials[name]))
        scene.add_geometry(card, node_name=name, geom_name=name)
    header, binary = _glb_parts(scene.export(file_type="glb"))
    _add_features(header, binary)
    path.write_bytes(glb_bytes(json.dumps(header).encode(), bytes(binary)))


def _add_features(header: dict, binary: bytearray) -> None:
    """COLOR_0 on the vertex-coloured card (a new accessor at the binary's end), the transform
    on the checker's texture info, the strength on the emissive material, unlit on the last."""
    mesh_of = {node["name"]: node["mesh"] for node in header["nodes"] if "mesh" in node}
    primitive_of = lambda name: header["meshes"][mesh_of[name]]["primitives"][0]  # noqa: E731
    primitive_of("vertex colours")["attributes"]["COLOR_0"] = _append_accessor(header, binary, CORNER_COLOURS, "VEC4")
    primitive_of("texCoord 1")["attributes"]["TEXCOORD_1"] = _append_accessor(header, binary, UPRIGHT_UVS, "VEC2")
    material_of = lambda name: header["materials"][header["meshes"][mesh_of[name]]["primitives"][0]["material"]]  # noqa: E731
    texture_info = material_of("transform")["pbrMetallicRoughness"]["baseColorTexture"]
    texture_info.setdefault("extensions", {})["KHR_texture_transform"] = TEXTURE_TRANSFORM
    material_of("emissive").setdefault("extensions", {})["KHR_materials_emissive_strength"] = {
        "emissiveStrength": EMISSIVE_STRENGTH}
    material_of("unlit").setdefault("extensions", {})["KHR_materials_unlit"] = {}
    material_of("texCoord 1")["pbrMetallicRoughness"]["baseColorTexture"]["texCoord"] = 1
    header["extensionsUsed"] = sorted(set(header.get("extensionsUsed", []))
                                      | {"KHR_texture_transform", "KHR_materials_emissive_strength", "KHR_materials_unlit"})


def _append_accessor(header: dict, binary: bytearray, values: np.ndarray, kind: str) -> int:
    """A float accessor of ``values`` in a new buffer view at the binary's end; its index."""
    offset = (len(binary) + 3) // 4 * 4
    binary.extend(b"\0" * (offset - len(binary)) + values.tobytes())
    header["buffers"][0]["byteLength"] = len(binary)
    header["bufferViews"].append({"buffer": 0, "byteOffset": offset, "byteLength": values.nbytes})
    header["accessors"].append({"bufferView": len(header["bufferViews"]) - 1, "componentType": 5126,
                                "count": len(values), "type": kind})
    return len(header["accessors"]) - 1


def _glb_parts(data: bytes) -> tuple[dict, bytearray]:
    length = struct.unpack("<I", data[12:16])[0]
    binary_length = struct.unpack("<I", data[20 + length:24 + length])[0]
    return json.loads(data[20:20 + length]), bytearray(data[28 + length:28 + length + binary_length])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    card_check_arguments(parser)
    args = parser.parse_args()
    folder, model, scene = card_scene(args, "features", write_cards)
    renderer = Renderer(scene)
    ours = renderer.render("reference", args.spp, pixel_filter="box")
    mask = interior(renderer, scene.camera)
    objects = renderer.aovs(["object"])["object"]
    renderer.release()
    theirs = cycles_card_render(args, scene, folder, model, "features", ours)
    print(f"glTF feature cards {args.size}x{int(args.size * 0.75)}, {args.spp} spp each, {args.env.name}:")
    index = {obj.name: k for k, obj in enumerate(scene.objects)}
    regions = {"interior": mask, **{f"{name} card": mask & (objects == index[name]) for name in CARDS}}
    print_regions(ours, theirs, regions)
    print(f"images: {folder / 'features.png'} (fsgl | Cycles)")


if __name__ == "__main__":
    main()
