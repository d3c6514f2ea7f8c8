# Planar 3-link arm of thesis 6.3.4: "vertical position" and "point downwards" blended as
# two candidate strict hierarchies (6.6) with precisions w1 I and w2 I (set per run with
# set_precision / HierarchyBlend.set_weights). The two tasks are only components of the
# hierarchies, not objectives of their own.
description: Planar 3-link arm, soft weighting of two strict hierarchies
robot: planar_3link
tick: 0.01
solver: daqp
damping: 1.0e-6
tasks:
  - name: vertical
    type: linear            # the tool's height: A = the z row of the tool Jacobian, set per tick
    dim: 1
    gain: 10.0
  - name: pointing
    type: orientation       # the tool points down
    frame: tool
    gain: 10.0
  - name: vertical_first
    type: hierarchy
    order: [vertical, pointing]
    weight: 1.0
  - name: pointing_first
    type: hierarchy
    order: [pointing, vertical]
    weight: 0.0
limits:
  configuration: {gain: 0.95}
