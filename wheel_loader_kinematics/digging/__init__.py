"""
The loader digging a pile: the material, the forces of cutting it, the pile.

The first layer of the digging model, on numpy and scipy and the core only
(and the loader's kinematics; nothing of ROS, the node, the bags, the
hydraulics or the optimiser):

* :mod:`~wheel_loader_kinematics.digging.material`: the material dug
  (unit weight, friction angles, cohesion, adhesion, angle of repose, loose
  and bank densities), its built-in presets and its ``material:`` section;
* :mod:`~wheel_loader_kinematics.digging.earthmoving`: the Fundamental
  Earthmoving Equation (Reece 1964, in McKyes' 1985 wedge form) and the
  separate resistances a bucket meets besides the wedge: the lip's and the
  floor's penetration, the surcharge on the wedge, the friction of the
  floor and of the heel;
* :mod:`~wheel_loader_kinematics.digging.pile`: the planar heap in front of
  the machine, as a profile polyline, cut by the bucket and refilled by what
  it spills, its material conserved;
* :mod:`~wheel_loader_kinematics.digging.bucket`: the bucket's section at a
  pose, its struck and heaped capacity, its contents (level fill under the
  repose heap, spill, mass, centre, inertia);
* :mod:`~wheel_loader_kinematics.digging.resistance`: the digging wrench on
  the bucket at one step, and the material a step moves into the bucket;
* :mod:`~wheel_loader_kinematics.digging.run`: a scripted, quasi-static dig
  of the loader into a pile, its cylinder forces by the loader's statics
  (the truth of the material estimation), and the loading programme, the
  operator's bucket-filling cycle the ``dig`` subcommand runs;
* :mod:`~wheel_loader_kinematics.digging.cycle`: the short-loading cycle after
  the dig: reverse while raising, to the truck, dump, back off, return;
* :mod:`~wheel_loader_kinematics.digging.summary`: what a scripted dig did:
  its columns, payload, fill factor, mass balance, chamber pressures against
  the main relief and energy ledger (the ``dig`` subcommand's).

Manual: doc/digging.md.
"""
