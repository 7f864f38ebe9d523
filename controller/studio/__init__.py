"""The studio: a timeline and graph editor in the browser, served by ``servotween studio``, with the robot
following the playhead (docs/studio.md)."""
