"""The shaking scenario (thesis ch. 5, Fig. 5.3; ``docs/method.md``): Unitree G1 on a fixed
base reaches for a bottle on a tray, grasps it between its palms, brings it in front of its
chest and shakes it with both shoulder pitch joints.

* :mod:`.scene`: the compiled scene (tray, free bottle, the grasp's welds) and :func:`.scene.place`;
* :mod:`.grasp`: the palms' grasp poses and the weld grasp (:class:`.grasp.Grasp`);
* :mod:`.teacher`: the scripted teacher's demonstrations (bimanual recordings).
"""
