"""Emulated Crazyflie firmware: names, units, rates and behaviour of the real one."""
