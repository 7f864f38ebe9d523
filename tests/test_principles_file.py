"""The animation principles in the file: each field parsed with the one-line located errors of every other
field (a bad amount, a non-increasing `timing`, an unknown joint, a `time` longer than its segment, a clip that
names a joint the robot lacks, a clip file that does not exist, ...)."""

from __future__ import annotations

import pytest

from servotween.controller.cli.main import main
from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.principles import ClipLayer, Exaggerate, FollowThrough, NoiseLayer, Overlap

from _documents import fails_to_load, write

KEYS = """\
keyframes:
  - t: 0.5
    pose: {shoulder: 0, elbow: 0}
  - t: 1.5
    pose: {shoulder: 60, elbow: 30}
"""


def test_every_principle_parses_into_its_fields(tmp_path):
    write(tmp_path, "keyframes:\n  - {t: 0, pose: {shoulder: 0, wrist_pitch: 0}}\n"
                    "  - {t: 2, pose: {shoulder: 3, wrist_pitch: 5}}\n", "breathe.yaml")
    path = write(tmp_path, """\
keyframes:
  - t: 0.5
    pose: {shoulder: 0, elbow: 0}
    anticipate: {amount: 0.2, time: 0.3}
  - t: 1.5
    pose: {shoulder: 60, elbow: 30}
timing: [[0, 0], [1.5, 2.0], [4, 4.5]]
modifiers:
  - exaggerate: {factor: 1.25, about: {shoulder: 10, elbow: 0}}
  - overlap: 0.08
    joints: [shoulder, elbow]
  - follow_through: {frequency: 3.0, damping: 0.3}
    joints: [elbow]
layers:
  - clip: breathe.yaml
    weight: 0.5
    loop: true
    start: 0.25
    fade: {in: 1.0, out: 0.5}
  - noise: {amplitude: 1.5, frequency: 0.4, seed: 7}
    joints: [wrist_pitch]
""", "wave.yaml")
    anim = load_animation(path)
    a = anim.keyframes[0].anticipate
    assert (a.amount, a.time, a.line) == (0.2, 0.3, 4)
    assert anim.timing.old == (0, 1.5, 4) and anim.timing.new == (0, 2.0, 4.5)
    ex, ov, ft = anim.modifiers
    assert isinstance(ex, Exaggerate) and ex.about == {"shoulder": 10, "elbow": 0} and ex.joints == ("shoulder", "elbow")
    assert isinstance(ov, Overlap) and ov.delay == 0.08 and ov.line == 10
    assert isinstance(ft, FollowThrough) and (ft.frequency, ft.damping, ft.joints) == (3.0, 0.3, ("elbow",))
    clip, noise = anim.layers
    assert isinstance(clip, ClipLayer) and (clip.weight, clip.loop, clip.start) == (0.5, True, 0.25)
    assert (clip.fade.fade_in, clip.fade.fade_out) == (1.0, 0.5) and clip.joints == ("shoulder", "wrist_pitch")
    assert clip.clip.source == tmp_path / "breathe.yaml"
    assert isinstance(noise, NoiseLayer) and (noise.amplitude, noise.frequency, noise.seed) == (1.5, 0.4, 7)
    assert noise.joints == ("wrist_pitch",)            # a joint only the clip animates, named after it
    assert anim.layer_joints == ("wrist_pitch",) and anim.driven_joints == ("shoulder", "elbow", "wrist_pitch")
    # Labels name each step as check's messages do.
    assert [m.label for m in anim.modifiers] == ["exaggerate × 1.25", "overlap 0.08 s",
                                                 "follow_through 3 Hz, damping 0.3"]
    assert [la.label for la in anim.layers] == ["clip layer breathe.yaml", "noise layer"]


BAD = [
    # anticipate
    (KEYS.replace("    pose: {shoulder: 0, elbow: 0}\n", "    pose: {shoulder: 0, elbow: 0}\n"
                  "    anticipate: {amount: 2, time: 0.3}\n"), 4,
     ["keyframes[0].anticipate.amount: expected an amount > 0 and <= 1", "got 2"]),
    (KEYS.replace("    pose: {shoulder: 0, elbow: 0}\n", "    pose: {shoulder: 0, elbow: 0}\n"
                  "    anticipate: {amount: 0.2}\n"), 4, ["keyframes[0].anticipate: missing required field 'time'"]),
    (KEYS.replace("    pose: {shoulder: 0, elbow: 0}\n", "    pose: {shoulder: 0, elbow: 0}\n"
                  "    anticipate: {amount: 0.2,\n                 time: 1.2}\n"), 5,
     ["keyframes[0].anticipate.time: expected a time shorter than the segment it anticipates, 1 s",
      "joint 'shoulder'", "line 6", "got 1.2"]),
    (KEYS + "    anticipate: {amount: 0.2, time: 0.3}\n", 6,
     ["keyframes[1].anticipate: no joint of this key has a later key"]),
    ("keyframes:\n  - t: 0\n    pose: {shoulder: 0}\n    anticipate: {amount: 0.5, time: 0.25}\n"
     "  - {t: 0.25, pose: {base: 0}}\n  - {t: 1, pose: {shoulder: 10, base: 1}}\n", 4,
     ["keyframes[0].anticipate.time: the anticipation key would fall at t = 0.25 s, where keyframes[1] is"]),
    # timing
    (KEYS + "timing: [[0, 0], [1.5, 2.0], [1.0, 4.5]]\n", 6,
     ["timing[2]: old time 1 s is not after the previous pair's 1.5 s (timing[1]); both columns must strictly"]),
    (KEYS + "timing:\n  - [0, 0]\n  - [1, 2]\n  - [2, 2]\n", 9, ["timing[2]: new time 2 s is not after"]),
    (KEYS + "timing: [[1, 0]]\n", 6, ["timing: moves the key at t = 0.5 s to -0.5 s; key times must stay in 0"]),
    (KEYS + "timing: [[0, 1, 2]]\n", 6, ["timing[0]: expected a pair [old time, new time]"]),
    # modifiers
    (KEYS + "modifiers:\n  - exaggerate: {factor: 1.5}\n    joints: [shoulder, elbw]\n", 8,
     ["modifiers[0].joints[1]: joint 'elbw' is not one the keyframes animate (did you mean 'elbow'?)"]),
    (KEYS + "modifiers:\n  - exaggerate: {factor: 4}\n", 7,
     ["modifiers[0].exaggerate.factor: expected a factor > 0 and <= 3, got 4"]),
    (KEYS + "modifiers:\n  - exaggerate: {factor: 1.5, about: {shoulder: 3}}\n", 7,
     ["no value for joint 'elbow'"]),
    (KEYS + "modifiers:\n  - exaggerate: {factor: 1.5, about: median}\n", 7, ["unknown about 'median'"]),
    (KEYS + "modifiers:\n  - overlap: 0.1\n    joints: [elbow]\n", 8,
     ["overlap needs at least two joints (the first leads, the others trail), got 1"]),
    (KEYS + "modifiers:\n  - overlap: -0.1\n", 7, ["modifiers[0].overlap: expected a delay > 0"]),
    (KEYS + "modifiers:\n  - follow_through: {frequency: 3, damping: 0}\n", 7,
     ["modifiers[0].follow_through.damping: expected a damping ratio > 0 and <= 10"]),
    (KEYS + "modifiers:\n  - follow_through: {frequency: 0, damping: 0.5}\n", 7,
     ["modifiers[0].follow_through.frequency: expected a frequency > 0 and <= 100 Hz"]),
    (KEYS + "modifiers:\n  - exaggerate: {factor: 1.5}\n    overlap: 0.1\n", 7,
     ["modifiers[0]: expected exactly one modifier (exaggerate, overlap, follow_through) in each entry, "
      "got exaggerate and overlap"]),
    (KEYS + "modifiers:\n  - exagerate: {factor: 1.5}\n", 7, ["unknown field 'exagerate' (did you mean 'exaggerate'?)"]),
    (KEYS + "rotations:\n  head:\n    joints: [neck_yaw, neck_pitch, neck_roll]\n    order: ZYX\n"
            "    keys: [{t: 0, euler: [0, 0, 0]}]\nmodifiers:\n  - overlap: 0.1\n    joints: [shoulder, neck_yaw]\n",
     13, ["joint 'neck_yaw' is driven by rotation 'head' (line 7); modifiers and layers change joint tracks only"]),
    # layers
    (KEYS + "layers:\n  - clip: missing.yaml\n", 7, ["layers[0].clip: clip file 'missing.yaml' not found"]),
    (KEYS + "layers:\n  - clip: self.yaml\n", 7, ["layers[0].clip: clip 'self.yaml' includes itself (self.yaml -> "
                                                  "self.yaml)"]),
    (KEYS + "layers:\n  - noise: {amplitude: 1, frequency: 0.5}\n    weight: 2\n", 8,
     ["layers[0].weight: weight is a clip layer's"]),
    (KEYS + "layers:\n  - noise: {amplitude: 1, frequency: 0.5, seed: -1}\n", 7,
     ["layers[0].noise.seed: expected a whole number in 0.."]),
    (KEYS + "layers:\n  - noise: {amplitude: 1, frequency: 0.5}\n    fade: {in: -1}\n", 8,
     ["layers[0].fade.in: expected a number >= 0"]),
    (KEYS + "layers:\n  - noise: {amplitude: 1, frequency: 0.5}\n    joints: [tail]\n", 8,
     ["joint 'tail' is not one the keyframes animate"]),
    (KEYS + "layers:\n  - clip: radians.yaml\n", 7, ["clip 'radians.yaml' is in rad, this animation in deg"]),
    (KEYS + "layers:\n  - clip: move.yaml\n    loop: yes please\n", 8, ["layers[0].loop: expected true or false"]),
    (KEYS + "layers:\n  - clip: still.yaml\n", 7, ["clip 'still.yaml' has a single key time (0 s)"]),
]


@pytest.mark.parametrize("text, line, fragments", BAD, ids=range(len(BAD)))
def test_bad_values_are_one_line_errors_at_their_line(tmp_path, text, line, fragments):
    write(tmp_path, "units: rad\nkeyframes:\n  - {t: 0, pose: {shoulder: 0}}\n  - {t: 1, pose: {shoulder: 1}}\n",
          "radians.yaml")
    write(tmp_path, "keyframes:\n  - {t: 0, pose: {shoulder: 0}}\n", "still.yaml")
    write(tmp_path, "keyframes:\n  - {t: 0, pose: {shoulder: 0}}\n  - {t: 1, pose: {shoulder: 1}}\n", "move.yaml")
    path = write(tmp_path, text, "self.yaml" if "self.yaml" in text else "anim.yaml")
    # an anticipation key that does not fit its segment is found when the keys are built: compiling
    fails_to_load(lambda p: compile_animation(load_animation(p)), path, line, *fragments)


def test_an_error_inside_a_clip_names_the_clip_file_and_its_line(tmp_path):
    clip = write(tmp_path, "keyframes:\n  - {t: 0, pose: {shoulder: 0}}\n  - {t: 0, pose: {shoulder: 1}}\n",
                 "breathe.yaml")
    path = write(tmp_path, KEYS + "layers:\n  - clip: breathe.yaml\n", "anim.yaml")
    e = fails_to_load(lambda p: load_animation(p), clip, 3, "is not after the previous key's")
    with pytest.raises(type(e)) as info:
        load_animation(path)
    assert str(info.value) == str(e)


def test_a_clip_joint_the_robot_lacks_names_the_clip_file_and_its_line(tmp_path, capsys):
    write(tmp_path, "keyframes:\n  - {t: 0, pose: {shoulder: 0}}\n  - {t: 1, pose: {shoulder: 1, tail: 4}}\n",
          "wag.yaml")
    path = write(tmp_path, KEYS + "layers:\n  - clip: wag.yaml\n", "anim.yaml")
    for command in ("check", "play"):
        assert main([command, str(path), "--robot", "arm"] + (["--fast"] if command == "play" else [])) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"servotween: {tmp_path / 'wag.yaml'}:3:"), err
        assert "keyframes[1].pose.tail: robot 'arm' (bundled) has no joint 'tail'" in err and "\n" not in err


def test_a_follow_through_that_would_ring_on_for_ten_minutes_is_an_error_at_its_line(tmp_path, capsys):
    path = write(tmp_path, KEYS + "modifiers:\n  - follow_through: {frequency: 0.5, damping: 0.0001}\n", "anim.yaml")
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"servotween: {path}:7: follow_through 0.5 Hz, damping 0.0001: joint 'shoulder': it would take "
                   "more than 600 s to settle within 0.1 % of its range (raise the damping)")


def test_a_follow_through_faster_than_ten_hertz_is_warned_at_its_line(tmp_path):
    from servotween.controller.document.compile import compile_animation

    path = write(tmp_path, KEYS + "modifiers:\n  - follow_through: {frequency: 15, damping: 0.5}\n", "anim.yaml")
    motion = compile_animation(load_animation(path))
    assert [w for w in motion.warnings if "Hz" in w] == [
        f"{path}:7: follow_through at 15 Hz: a servo at a 100 Hz control rate gets fewer than ten setpoints per "
        "period; it may not follow"]
