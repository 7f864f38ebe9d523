"""glTF 2.0 scenes as animations: the container (read with pygltflib), the map from nodes to joints, and the
conversion that keeps glTF's STEP, LINEAR and CUBICSPLINE meaning.

Entry point: :func:`load_gltf_animation` returns the same :class:`~..animation.Animation` that
``load_animation`` returns for an animation file, so compiling, checking and playing are unchanged;
:func:`read_animation` takes either (what ``--map`` gives the commands); :func:`animation_text` writes one as
an animation file (what ``servotween import`` writes).

Imports: ``servotween.interp``, ``controller.errors``, ``controller.terms`` and ``controller.document``.
"""

from .convert import GLTF_SUFFIXES, GltfImport, import_gltf, load_gltf_animation, read_animation
from .text import animation_text

__all__ = ["GLTF_SUFFIXES", "GltfImport", "animation_text", "import_gltf", "load_gltf_animation", "read_animation"]
