# The board's firmware and what tests it (docs/hardware.md):
#   make                 everything below, into $(BUILD) (default firmware/build)
#   make firmware        the sketch for the Mega 2560 (arduino-mk): $(BUILD)/avr/hexgait_bridge.elf/.hex
#   make harness         the emulated board (simavr, its UART on a pty): $(BUILD)/hexgait_sim
#   make host            the protocol core for the host (ctypes tests): $(BUILD)/libhexgait_core.so
#   make size            flash and RAM of the firmware (avr-size)
#   make check-header    the generated header matches configs/calibration
#   make upload MONITOR_PORT=/dev/ttyACM0   flash a board over USB
# Options: LINK_SERIAL=0..3 (the radio's UART; default the header's HEXGAIT_LINK_UART, 1),
#          RELAXED_PULSE_US=0 (no free pulses while relaxed), BUILD=DIR, PYTHON=...
# Needs gcc-avr avr-libc arduino-core-avr arduino-mk (firmware), simavr libsimavr-dev
# libelf-dev pkg-config (harness), gcc (host).

HERE := $(dir $(abspath $(lastword $(MAKEFILE_LIST))))
BUILD ?= $(HERE)build
BUILD := $(abspath $(BUILD))
SKETCH := $(HERE)hexgait_bridge
PYTHON ?= python3
CC ?= gcc

CORE_SRC := $(SKETCH)/hexgait_core.c
CORE_HDR := $(SKETCH)/hexgait_core.h $(SKETCH)/hexgait_config.h
SKETCH_SRC := $(wildcard $(SKETCH)/*.c $(SKETCH)/*.h $(SKETCH)/*.ino)
EXTRA_CFLAGS ?=
HOST_CFLAGS := -O2 -std=c11 -Wall -Wextra -Wno-unused-const-variable -fPIC $(EXTRA_CFLAGS)
SIM_CFLAGS := -O2 -std=gnu11 -Wall -Wextra -Wno-unused-const-variable \
	-I$(SKETCH) -I/usr/include/simavr $(shell pkg-config --cflags simavr 2>/dev/null)
SIM_LIBS := $(shell pkg-config --libs simavr 2>/dev/null) -lelf -lpthread -lutil

AVR_ARGS := OBJDIR=$(BUILD)/avr
ifdef LINK_SERIAL
AVR_ARGS += LINK_SERIAL=$(LINK_SERIAL)
endif
ifdef RELAXED_PULSE_US
AVR_ARGS += RELAXED_PULSE_US=$(RELAXED_PULSE_US)
endif

.PHONY: all firmware harness host size check-header upload clean

all: firmware harness host

firmware: $(BUILD)/avr/hexgait_bridge.elf

# arduino-mk decides what to rebuild; a changed option needs a clean build dir
$(BUILD)/avr/hexgait_bridge.elf: $(SKETCH_SRC)
	$(MAKE) -C $(SKETCH) $(AVR_ARGS)

harness: $(BUILD)/hexgait_sim

$(BUILD)/hexgait_sim: $(HERE)harness/hexgait_sim.c $(SKETCH)/hexgait_config.h
	@mkdir -p $(BUILD)
	$(CC) $(SIM_CFLAGS) $< -o $@ $(SIM_LIBS)

host: $(BUILD)/libhexgait_core.so

$(BUILD)/libhexgait_core.so: $(CORE_SRC) $(CORE_HDR)
	@mkdir -p $(BUILD)
	$(CC) $(HOST_CFLAGS) -shared $< -o $@

size: firmware
	avr-size --mcu=atmega2560 -C --format=avr $(BUILD)/avr/hexgait_bridge.elf

check-header:
	$(PYTHON) $(HERE)../scripts/gen_firmware_header.py --check

upload: firmware
	$(MAKE) -C $(SKETCH) $(AVR_ARGS) upload

clean:
	rm -rf $(BUILD) $(SKETCH)/build-*
