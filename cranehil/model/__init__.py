"""Crane model math shared by the devices that are programmed with it: kinematics and cylinder geometry.

Plain functions over numbers, no I/O. The plant uses them as the physical
geometry, the controller and the valve firmware as their model of the crane.
"""
