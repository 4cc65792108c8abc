"""pbd_drake: robot Programming by Demonstration that copes with suboptimal demonstrations.

An implementation of J. R. Chen, *Coping with Demonstration Suboptimality in Robot
Programming by Demonstration* (ANU, 2001), built as Drake systems diagrams.

Subpackages
-----------
task
    The spindle-assembly task: geometry (one data file), the contact-state oracle,
    true C-surface parameters, the C-space metric and the Drake models.
"""

__version__ = "0.1.0"
