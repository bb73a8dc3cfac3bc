"""Synthetic changing indoor scenes written in the 3RScan format (``rio3d synth``)."""

GENERATOR_VERSION = 5
"""Bumped whenever the generator's output changes, so that cached datasets are remade.

2: the ground truth is the best fit to the fused scans plus annotation noise
(:mod:`rio3d.synth.annotate`); version 1 wrote the exact simulation poses.
3: furniture stands against walls, more small items and clutter (books, monitors, vases,
shoes, baskets), large furniture moves four times as readily; version 1's rooms are the
``simple`` preset.
4: each instance's annotated box (``semseg.v2.json`` obb) is its whole model's box at its
true pose, centred on the symmetry axis of a symmetric model; version 3 wrote the box of the
labelled vertices, which a partly scanned object shifts. The rooms and scans are those of
version 3. A dataset folder records its version, and resuming one of another version is
refused.
5: details and destinations (the ``default`` preset only): pictures on the walls,
radiators under windows, heaps of clothes (non-rigid), a microwave and a kettle in kitchens,
other designs of sofas (loose cushions), chairs (arms, slats), tables (trestle), boxes (lids)
and bins (pedal); moves across the room end against a wall or beside furniture, and small
floor objects may be put on furniture; the scans' pose drift is halved; a moved object's
ground-truth fit that slides more than 4 cm from the simulation pose is not used. The
``simple`` and ``tiny`` presets write what version 4 wrote, byte for byte (only
``.synth/config.json`` differs)."""
