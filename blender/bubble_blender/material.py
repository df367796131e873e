"""Materials for the imported films, borders and wires, in Cycles' and EEVEE's terms.

The film is Cycles' own thin-film model: a Principled BSDF that transmits everything
(Transmission 1, IOR 1.0: a free-standing film bends no light) with its Thin Film
Thickness read per vertex from the `_THICKNESS` attribute (nm, what Bubble simulated)
and Thin Film IOR its bubble's film IOR (1.33 for soapy water): one film material per
refractive index, so each bubble keeps its own."""

import bpy


def _principled(name):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    bsdf = nodes.get("Principled BSDF")
    return mat, bsdf


def film(ior=1.33):
    mat, bsdf = _principled(f"Bubble film IOR {ior:.4g}")
    bsdf.inputs["Base Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.0
    bsdf.inputs["IOR"].default_value = 1.0
    bsdf.inputs["Transmission Weight"].default_value = 1.0
    bsdf.inputs["Thin Film IOR"].default_value = float(ior)
    attr = mat.node_tree.nodes.new("ShaderNodeAttribute")
    attr.attribute_name = "_THICKNESS"
    attr.location = (-300, -200)
    mat.node_tree.links.new(attr.outputs["Fac"], bsdf.inputs["Thin Film Thickness"])
    return mat


def water():
    """The liquid of a Plateau border: clear water."""
    mat, bsdf = _principled("Bubble Plateau border")
    bsdf.inputs["Base Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.0
    bsdf.inputs["IOR"].default_value = 1.33
    bsdf.inputs["Transmission Weight"].default_value = 1.0
    return mat


def wire():
    """A bubble wand's wire: brushed metal."""
    mat, bsdf = _principled("Bubble wire")
    bsdf.inputs["Base Color"].default_value = (0.8, 0.8, 0.82, 1.0)
    bsdf.inputs["Metallic"].default_value = 1.0
    bsdf.inputs["Roughness"].default_value = 0.3
    return mat
