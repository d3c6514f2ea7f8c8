"""Contact bit masks shared by robots and scene objects.

MuJoCo makes a contact between geoms a and b when ``contype_a & conaffinity_b`` or
``contype_b & conaffinity_a`` is non-zero. With the masks below:

* robot geoms touch the floor and free objects, not each other (self-collision is off: the
  URDF collision meshes of neighbouring links overlap at many postures);
* free objects (bottle, tray) touch everything;
* held tools (the broom) touch the floor and free objects, not the robot holding them.
"""

from __future__ import annotations

FLOOR = 1
ROBOT = 2
OBJECT = 4
HELD_TOOL = 8

#: (contype, conaffinity) of each kind of geom.
FLOOR_MASKS = (FLOOR, ROBOT | OBJECT)
ROBOT_MASKS = (ROBOT, FLOOR | OBJECT)
OBJECT_MASKS = (OBJECT, FLOOR | ROBOT | OBJECT)
HELD_TOOL_MASKS = (HELD_TOOL, FLOOR | OBJECT)
VISUAL_MASKS = (0, 0)

#: Geom groups: what the default renderer shows (0-2) and what it hides (3-5).
VISUAL_GROUP = 1
OBJECT_GROUP = 2
COLLISION_GROUP = 3
SITE_GROUP = 4
