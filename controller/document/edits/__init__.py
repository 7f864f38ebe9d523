"""In-place edits of a user's files: the smallest change to the text, comments and layout kept, verified by
reading the result again.

- :mod:`.animation`: an animation file's pose values, key times, eases, methods, tangents, anticipation, keys
  added and deleted (what the studio edits);
- :mod:`.config`: a robot config's per-joint ``lead`` (what ``identify --write`` stores).

Both stand on the marks the document loader keeps (:mod:`..source`) and the text helpers of :mod:`..writer`.
"""
