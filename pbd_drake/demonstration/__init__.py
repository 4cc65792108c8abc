"""Demonstrations of the spindle-assembly task (thesis §2.5).

- :mod:`.features`     named features of the geometry and spindle kinematics;
- :mod:`.strategies`   the Table 5.1 strategies as phases of feature-relative sub-goals;
- :mod:`.person`       the simulated blindfolded, non-expert demonstrator (a LeafSystem);
- :mod:`.hand`         the hand's impedance and the base-board's friction (LeafSystems);
- :mod:`.sensors`      pose sensor (the Polhemus), support force/torque sensors (the JR3s),
  the wrench applied to the spindle, and the live contact-state oracle (LeafSystems);
- :mod:`.rig`          ``AddRig`` and ``MakeDemonstrationDiagram``: the rig of thesis Fig. 2.5 as a
  diagram, driven by the simulated person;
- :mod:`.teleop`       a person at Meshcat's keys or gamepad driving the hand (a LeafSystem);
- :mod:`.live`         a live demonstration in the browser, paced to the wall clock;
- :mod:`.keyscript`    scripted key presses that stand in for that person (tests, benchmarks);
- :mod:`.recording`    the recording format: write, read and validate, CSV import, with
  :mod:`.npz_members` (the defensive ``.npz`` reader), :mod:`.recording_metadata` (the
  ``metadata`` fields and their checks) and :mod:`.recording_checks` (bounds and validation);
- :mod:`.session`      one demonstration run end to end, and the bundled set of six.
"""
