"""The crane model shared by the devices programmed with it: the crane files (nominal data sheets, read once
into a `CraneSpec` by `crane`), kinematics, cylinder geometry, flow characteristics and the natural-frequency
estimate.

Apart from reading the crane files, plain functions over numbers. The plant uses them as the physical
geometry, the controller and the valve firmware as their model of the crane.
"""
