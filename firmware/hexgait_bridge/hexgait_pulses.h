/* hexgait_pulses.h: the servo pulse generator (AVR only; replaces the Servo library that
 * Debian's Arduino core lacks, and can send the 50 us pulse that frees a KRS servo). One
 * 16-bit timer, Timer1, serves the 12 channels in turn, in the two interleaved groups of
 * HEXGAIT_SERVO_GROUP (12 pulses of up to 2.5 ms do not fit in 20 ms one after another):
 * one pulse per channel every HEXGAIT_SERVO_PERIOD_US, in a fixed slot of the period. The
 * widths come from hg_servo_next_us() (slew towards the clamped target, or the relaxed
 * free pulse), asked once per period per channel, just before its pulse. Timer1 and its
 * compare A interrupt are this module's; Timer0 stays the Arduino core's (millis). */
#ifndef HEXGAIT_PULSES_H
#define HEXGAIT_PULSES_H

#include <stdint.h>

#include "hexgait_core.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HG_GROUP_COUNT HEXGAIT_SERVO_GROUP_COUNT

/* ports[i], masks[i]: channel i's output register and bit (the sketch looks them up with
 * the Arduino core's pin tables). The pins must already be outputs, driven low. */
void hg_pulses_start(hg_board *board, volatile uint8_t *const ports[HEXGAIT_SERVO_COUNT],
                     const uint8_t masks[HEXGAIT_SERVO_COUNT]);

/* Periods started per group since hg_pulses_start (a liveness check for debugging). */
uint16_t hg_pulses_periods(uint8_t group);

#ifdef __cplusplus
}
#endif

#endif /* HEXGAIT_PULSES_H */
