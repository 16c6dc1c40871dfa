/* hexgait_core.h: the board's half of the link protocol (docs/protocol.md) in plain C.
 *
 * Framing (COBS, 0x00 delimiter), CRC-16/XMODEM, message parsing and bounds, the board's
 * state machine (handshake, arm/disarm, POSE order, watchdog), clamping and slew, report
 * encoding. No Arduino header and no I/O: the sketch feeds it bytes and the millisecond
 * clock, and the pulse generator asks it for each channel's next pulse. The same file is
 * compiled by the host gcc for the tests (tests/test_firmware_core.py, through ctypes),
 * which hold it to hexgait/hardware/protocol.py, hexgait/hardware/virtual/board.py and tests/golden/.
 *
 * Threading on the AVR: everything here runs in the main loop except hg_servo_next_us(),
 * which the pulse generator's timer interrupts call. The two share target_us, output_us
 * and relaxed; the main loop writes them with interrupts off (HG_ATOMIC), one value at a
 * time, so an interrupt never sees half of a 16-bit value. */
#ifndef HEXGAIT_CORE_H
#define HEXGAIT_CORE_H

#include <stdint.h>

#include "hexgait_config.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HG_FIRMWARE_MAJOR 0
#define HG_FIRMWARE_MINOR 1

/* Frame layout: type u8, seq u16, payload, crc u16 (little-endian) */
#define HG_HEADER_SIZE 3
#define HG_CRC_SIZE 2
#define HG_MAX_PAYLOAD 24 /* POSE, the longest message */
/* a decoded body is never longer than the encoded bytes it came from */
#define HG_MAX_BODY HEXGAIT_MAX_ENCODED_SIZE
/* the longest frame the board sends: REPORT, 18-byte body, +1 COBS, +1 delimiter */
#define HG_TX_MAX (HG_HEADER_SIZE + HEXGAIT_PAYLOAD_REPORT + HG_CRC_SIZE + 2)
#define HG_REPORT_WIRE_SIZE (HG_HEADER_SIZE + HEXGAIT_PAYLOAD_REPORT + HG_CRC_SIZE + 2)
#define HG_HELLO_ACK_WIRE_SIZE (HG_HEADER_SIZE + HEXGAIT_PAYLOAD_HELLO_ACK + HG_CRC_SIZE + 2)

/* Which side's messages a decoder accepts: the board receives types below 0x80. */
#define HG_ACCEPT_PC_TYPES 0    /* the board's decoder */
#define HG_ACCEPT_BOARD_TYPES 1 /* the PC's decoder (host tests only) */

/* Why a frame was dropped; the names are hexgait.hardware.protocol.DecodeStats' counters. */
enum hg_result {
    HG_OK = 0,
    HG_BAD_COBS = 1,
    HG_BAD_LENGTH = 2,
    HG_BAD_CRC = 3,
    HG_UNKNOWN_TYPE = 4,
    HG_BAD_FIELD = 5,
    HG_OVERSIZE = 6,
    HG_RESULT_COUNT = 7
};

/* The pulse generator sends no position pulse before an ARM or a DISARM(SAFE_STANCE):
 * RELAXED channels get the KRS free pulse, or nothing when built with
 * -DHEXGAIT_RELAXED_PULSE_US=0 (for servos that do not know the free pulse). */
#ifndef HEXGAIT_RELAXED_PULSE_US
#define HEXGAIT_RELAXED_PULSE_US HEXGAIT_FREE_PULSE_US
#endif

/* The watchdog trips early by what the safe stance takes to reach the pins from where the
 * outputs are (hg_watchdog_reach_ms), so that the safe stance is on every pin within
 * watchdog_ms of the last valid frame, from any pose: this fixed lead (a channel takes a new
 * value at its next pulse, up to one servo period (20 ms) plus that pulse (2.5 ms) later;
 * the rest covers millis()' 1 ms steps and the loop) plus the slew from the farthest output
 * to the safe stance at HEXGAIT_SLEW_US_PER_PERIOD. (The servos then settle: the PC's ARM
 * asks for a watchdog_ms that leaves them time, docs/hardware.md section 8.) */
#ifndef HEXGAIT_WATCHDOG_LEAD_MS
#define HEXGAIT_WATCHDOG_LEAD_MS (HEXGAIT_SERVO_PERIOD_US / 1000 + 10)
#endif

/* Touch debounce: a switch's new level counts after this many equal 1 ms samples. */
#ifndef HEXGAIT_TOUCH_DEBOUNCE_SAMPLES
#define HEXGAIT_TOUCH_DEBOUNCE_SAMPLES 3
#endif

/* Distance: the report carries the median of the last samples (one every 2 ms). */
#ifndef HEXGAIT_ADC_SAMPLES
#define HEXGAIT_ADC_SAMPLES 5
#endif

typedef struct hg_frame {
    uint8_t type;
    uint16_t seq;
    uint8_t len;
    uint8_t payload[HG_MAX_PAYLOAD];
} hg_frame;

typedef struct hg_decoder {
    uint8_t buf[HEXGAIT_MAX_ENCODED_SIZE];
    uint8_t len;
    uint8_t overflowed;
    uint16_t frames;                  /* valid frames, saturating */
    uint16_t count[HG_RESULT_COUNT];  /* per reason, saturating; count[HG_OK] unused */
    uint16_t bad;                     /* all reasons, saturating at 65535 */
} hg_decoder;

typedef struct hg_board {
    /* shared with the pulse generator's interrupts */
    volatile uint16_t target_us[HEXGAIT_SERVO_COUNT];
    volatile uint16_t output_us[HEXGAIT_SERVO_COUNT];
    volatile uint8_t relaxed; /* 1: every channel sends HEXGAIT_RELAXED_PULSE_US */

    uint8_t state;      /* HEXGAIT_STATE_* */
    uint8_t flags;      /* HEXGAIT_FLAG_* */
    uint8_t hello_done;
    uint16_t report_period_ms;
    uint16_t watchdog_ms;
    uint16_t watchdog_lead_ms;
    uint16_t last_rx_seq;
    uint16_t last_pose_seq;
    uint16_t tx_seq;
    uint16_t calibration_crc;
    uint32_t last_valid_rx_ms;
    uint32_t next_report_ms;
    uint16_t sessions_ended; /* times the board left ARMED (DISARM, HELLO or watchdog) */
    uint16_t watchdog_trips;
    hg_decoder dec;
} hg_board;

typedef struct hg_touch_debounce {
    uint8_t stable;                    /* debounced bits */
    uint8_t count[HEXGAIT_TOUCH_COUNT]; /* equal samples seen that differ from stable */
} hg_touch_debounce;

/* -- codec ------------------------------------------------------------------------------ */
uint16_t hg_crc16_xmodem(uint16_t crc, const uint8_t *data, uint16_t n);
/* COBS (canonical): returns the encoded length; no delimiter is added. */
uint16_t hg_cobs_encode(const uint8_t *in, uint16_t n, uint8_t *out);
/* Inverse of hg_cobs_encode (input without the delimiter): 0, or -1 on bad input. */
int hg_cobs_decode(const uint8_t *in, uint16_t n, uint8_t *out, uint16_t *out_n);
/* The payload size of a message type, or -1 for a type that does not exist. */
int hg_payload_size(uint8_t type);
/* The checks of docs/protocol.md section 2, in order, on one frame's COBS bytes. */
uint8_t hg_decode_body(const uint8_t *enc, uint16_t n, uint8_t accept, hg_frame *out);
/* One frame on the wire: COBS(type, seq, payload, crc) then 0x00; returns its length. */
uint16_t hg_encode_frame(uint8_t type, uint16_t seq, const uint8_t *payload, uint8_t len,
                         uint8_t *out);

void hg_decoder_init(hg_decoder *d);
/* One byte in. Returns HG_OK with *out filled when the byte completed a valid frame, the
 * reason when it completed a bad one, and 0xFF when it completed nothing. */
uint8_t hg_decoder_feed(hg_decoder *d, uint8_t byte, uint8_t accept, hg_frame *out);

/* -- the board -------------------------------------------------------------------------- */
/* The CRC-16/XMODEM of the servo table (pin, min, max, safe per channel), recomputed from
 * the header: what HELLO_ACK reports. */
uint16_t hg_calibration_crc(void);

void hg_board_init(hg_board *b);
/* One received byte at time now_ms; returns the length of a frame to send at once
 * (HELLO_ACK) written to tx (HG_TX_MAX bytes), or 0. */
uint8_t hg_board_rx(hg_board *b, uint8_t byte, uint32_t now_ms, uint8_t *tx);
/* Act on one valid frame (hg_board_rx calls it); same return as hg_board_rx. */
uint8_t hg_board_handle(hg_board *b, const hg_frame *f, uint32_t now_ms, uint8_t *tx);
/* The watchdog at time now_ms; returns 1 when a report is due (the next is scheduled). */
/* How long the safe stance takes to reach the pins from the outputs now (ms): the fixed
 * lead and the slew; the watchdog trips this much before watchdog_ms. */
uint16_t hg_watchdog_reach_ms(const hg_board *b);
uint8_t hg_board_tick(hg_board *b, uint32_t now_ms);
/* The REPORT frame (HG_REPORT_WIRE_SIZE bytes) with these sensor values. */
uint8_t hg_board_report(hg_board *b, uint8_t touch, uint16_t adc, uint32_t now_ms,
                        uint8_t *tx);
/* One servo period of channel ch: the output moves towards its target by at most
 * HEXGAIT_SLEW_US_PER_PERIOD; returns the pulse to send (HEXGAIT_RELAXED_PULSE_US when
 * relaxed). The pulse generator calls it once per period per channel. */
uint16_t hg_servo_next_us(hg_board *b, uint8_t ch);
/* All channels at once (host tests: the virtual board's servo tick). */
void hg_board_servo_period(hg_board *b);

/* -- sensors ---------------------------------------------------------------------------- */
/* raw: bit i set = foot i touching (polarity already applied); returns the debounced bits */
uint8_t hg_touch_update(hg_touch_debounce *t, uint8_t raw);
uint16_t hg_median_u16(const uint16_t *values, uint8_t n);

/* -- small helpers, exported for the tests ----------------------------------------------- */
uint8_t hg_seq_newer(uint16_t seq, uint16_t than);
uint16_t hg_clamp_us(uint8_t ch, uint16_t us);
/* sizeof of the structs, so that a test's mirror of them can check its layout */
uint16_t hg_sizeof(uint8_t which); /* 0 hg_board, 1 hg_decoder, 2 hg_frame */

#ifdef __cplusplus
}
#endif

#endif /* HEXGAIT_CORE_H */
