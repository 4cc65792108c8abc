"""The HDS systems' tests' discrete event controller, built around two real learned commands (the
``two_commands`` fixture of conftest.py)."""

from pydrake.systems.analysis import Simulator

from pbd_drake.learning.command_set import CommandSet
from pbd_drake.systems.controller_config import ControllerConfig
from pbd_drake.systems.discrete_event_controller import DiscreteEventController

RATE = 120.0


def make_dec(two_commands, *, commands=None, path=(916, 36634, 1), **kw):
    """A DEC in state 916 at the start of ``path``, ``commands`` (default: the two learned ones) keyed as given
    (or a whole ``CommandSet``)."""
    model, learned, a, b = two_commands
    if commands is not None and not isinstance(commands, CommandSet):
        commands = CommandSet({key: {"a": a, "b": b}[which] for key, which in commands.items()}, {},
                              learned.position_parameters, learned.force_parameters, learned.seed)
    wiring = {k: kw.pop(k) for k in ("constraint_sets", "contact_normals", "cspace") if k in kw}
    dec = DiscreteEventController(commands or learned, model.characteristic_length, ControllerConfig.thesis(**kw),
                                  rate=RATE, **wiring)
    simulator = Simulator(dec)
    context = simulator.get_mutable_context()
    dec.GetInputPort("desired_path").FixValue(context, path)
    dec.GetInputPort("contact_state").FixValue(context, [916.0])
    dec.GetInputPort("measured_pose").FixValue(context, a.position.X[0])
    simulator.Initialize()
    return dec, simulator, context
