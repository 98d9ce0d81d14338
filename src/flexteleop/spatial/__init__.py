"""What every spatial (3-D tip) teleoperator shares: ``ctr`` and ``ctr5`` both build on it.

* contracts (:mod:`~flexteleop.spatial.interfaces`): the shape-sensor reading, the joint
  command, the controller's output and the Protocols of plant, sensor, master, controller
  and environment for a robot whose tip moves in 3-D;
* tissue models (:mod:`~flexteleop.spatial.environment`): free space, plane and sphere
  tissue with a uniform or inclusion stiffness map, energy-based (conservative);
* masters (:mod:`~flexteleop.spatial.master`): a position source and a dynamic master
  in 3-D, and the step trajectory;
* joint drives (:mod:`~flexteleop.spatial.drives`): the massless PD drives integrated
  exactly over a tick, and the read side of the Slave Protocol, for the simulated plants;
* palpation (:mod:`~flexteleop.spatial.palpation`): the felt stiffness, defined once, and
  the verdicts of a scan (contrast, detection, localisation);
* metrics (:mod:`~flexteleop.spatial.metrics`): the settling time;
* run health (:mod:`~flexteleop.spatial.health`): the divergence / limit-cycle monitor
  both simulators feed every tick, for J joints with the rotation joints given;
* controllers (:mod:`~flexteleop.spatial.controllers`): the paper's eq. (19) position
  exchange and the joint-space rival for the tube pair and the N-tube robot, one gains
  record, one base, eq. (19) once;
* the shape sensor (:mod:`~flexteleop.spatial.sensor`) and the reading checks;
* the simulation loop and recorder (:mod:`~flexteleop.spatial.simulate`).

No system lives here, and this package imports none (``tests/package/test_layers.py``).
"""
