"""The animation principles in the file (docs/principles.md), applied in their order when a file is compiled:

- :mod:`.fields`: what the file says (``anticipate``, ``timing``, ``modifiers``, ``layers``), parsed and
  validated at their lines;
- :mod:`.keyed`: the keyed animation (anticipation keys inserted, ``timing`` applied);
- :mod:`.layering`: the modifiers and layers, applied to the compiled motion.
"""

from .fields import (Anticipate, ClipLayer, Exaggerate, Fade, FollowThrough, Joints, Layer, Modifier, NoiseLayer,
                     Overlap, Timing, check_timing, parse_anticipate, parse_layers, parse_modifiers, parse_timing)

__all__ = ["Anticipate", "ClipLayer", "Exaggerate", "Fade", "FollowThrough", "Joints", "Layer", "Modifier",
           "NoiseLayer", "Overlap", "Timing", "check_timing", "parse_anticipate", "parse_layers", "parse_modifiers",
           "parse_timing"]
