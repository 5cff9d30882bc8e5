"""A pure-Python virtual Crazyflie 2.0: rigid body, motors, and emulated firmware.

It is served in-process and lock-step (:class:`sitl.link.SitlLink`, URI ``sitl://``) or as real
CRTP over UDP (``cfctl sitl serve``) so that unmodified cflib connects to it.
"""
