# @GENERATED_BY@
#
# Out-of-tree FTDO-FTSMC controller app for the Crazyflie firmware.
#   make CRAZYFLIE_BASE=/path/to/crazyflie-firmware        # build build/cf2.bin
#   make cload                                              # flash over the radio (bootloader mode)

# Path to a crazyflie-firmware checkout (with its submodules)
CRAZYFLIE_BASE ?= ../crazyflie-firmware

# Kconfig fragment merged into the firmware configuration
OOT_CONFIG := $(PWD)/app-config

include $(CRAZYFLIE_BASE)/tools/make/oot.mk
