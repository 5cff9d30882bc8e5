"""C export of the FTDO-FTSMC cascade: an out-of-tree controller app for the Crazyflie firmware.

* :mod:`.generator` — params → app folder (`render_app`, `export_app`, the parameter table)
* :mod:`.ccore`     — host build of the portable core and its ctypes mirror (tests, SITL, bench)
* ``templates/``    — the app's files (Makefile, Kbuild, app-config, README, C sources)
"""
