"""The model of MODEL.md in Python: designs and presets, folding kinematics, crease law, bellow force and
energy, damping, and the jumper's equations of motion. No numerics beyond closed forms, no I/O."""
