/* hexgait_core.c: see hexgait_core.h. Mirrors hexgait/hardware/protocol.py (codec) and
 * hexgait/hardware/virtual/board.py (VirtualBoard, the board's behaviour) line for line where it
 * can; the host tests hold the two together. */
#include "hexgait_core.h"

#if defined(__AVR__)
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/crc16.h>
/* interrupts off around a store the pulse generator's interrupts read */
#define HG_ATOMIC_STORE(dst, value)  \
    do {                             \
        uint8_t hg_sreg_ = SREG;     \
        cli();                       \
        (dst) = (value);             \
        SREG = hg_sreg_;             \
    } while (0)
/* and around a load of a 16-bit value the interrupts write (two bytes on the AVR) */
#define HG_ATOMIC_LOAD(dst, src)     \
    do {                             \
        uint8_t hg_sreg_ = SREG;     \
        cli();                       \
        (dst) = (src);               \
        SREG = hg_sreg_;             \
    } while (0)
#else
#define HG_ATOMIC_STORE(dst, value) ((dst) = (value))
#define HG_ATOMIC_LOAD(dst, src) ((dst) = (src))
#endif

#define HG_NOTHING 0xFF

static uint16_t get16(const uint8_t *p) { return (uint16_t)(p[0] | ((uint16_t)p[1] << 8)); }

static void put16(uint8_t *p, uint16_t v) {
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static void put32(uint8_t *p, uint32_t v) {
    put16(p, (uint16_t)v);
    put16(p + 2, (uint16_t)(v >> 16));
}

static void sat_inc(uint16_t *v) {
    if (*v != 0xFFFF) (*v)++;
}

/* -- codec ------------------------------------------------------------------------------ */

uint16_t hg_crc16_xmodem(uint16_t crc, const uint8_t *data, uint16_t n) {
    for (uint16_t i = 0; i < n; i++) {
#if defined(__AVR__)
        crc = _crc_xmodem_update(crc, data[i]);
#else
        crc ^= (uint16_t)data[i] << 8;
        for (uint8_t bit = 0; bit < 8; bit++)
            crc = (crc & 0x8000) ? (uint16_t)((crc << 1) ^ 0x1021) : (uint16_t)(crc << 1);
#endif
    }
    return crc;
}

uint16_t hg_cobs_encode(const uint8_t *in, uint16_t n, uint8_t *out) {
    uint16_t code_at = 0, len = 1;
    uint8_t code = 1;
    out[0] = 0;
    for (uint16_t i = 0; i < n; i++) {
        if (in[i] == 0) {
            out[code_at] = code;
            code_at = len++;
            code = 1;
            out[code_at] = 0;
        } else {
            out[len++] = in[i];
            code++;
            if (code == 0xFF && i + 1 < n) { /* a full block of 254, and more to come */
                out[code_at] = code;
                code_at = len++;
                code = 1;
                out[code_at] = 0;
            }
        }
    }
    out[code_at] = code;
    return len;
}

int hg_cobs_decode(const uint8_t *in, uint16_t n, uint8_t *out, uint16_t *out_n) {
    uint16_t i = 0, o = 0;
    while (i < n) {
        uint8_t code = in[i];
        if (code == 0) return -1; /* a zero byte inside a frame */
        uint16_t end = (uint16_t)(i + code);
        if (end > n) return -1; /* the block runs past the end of the frame */
        for (uint16_t k = (uint16_t)(i + 1); k < end; k++) {
            if (in[k] == 0) return -1;
            out[o++] = in[k];
        }
        i = end;
        if (code < 0xFF && i < n) out[o++] = 0;
    }
    *out_n = o;
    return 0;
}

int hg_payload_size(uint8_t type) {
    switch (type) {
        case HEXGAIT_MSG_HELLO: return HEXGAIT_PAYLOAD_HELLO;
        case HEXGAIT_MSG_ARM: return HEXGAIT_PAYLOAD_ARM;
        case HEXGAIT_MSG_DISARM: return HEXGAIT_PAYLOAD_DISARM;
        case HEXGAIT_MSG_POSE: return HEXGAIT_PAYLOAD_POSE;
        case HEXGAIT_MSG_HEARTBEAT: return HEXGAIT_PAYLOAD_HEARTBEAT;
        case HEXGAIT_MSG_HELLO_ACK: return HEXGAIT_PAYLOAD_HELLO_ACK;
        case HEXGAIT_MSG_REPORT: return HEXGAIT_PAYLOAD_REPORT;
        default: return -1;
    }
}

/* the bounds of docs/protocol.md section 3 */
static uint8_t fields_ok(uint8_t type, const uint8_t *p) {
    switch (type) {
        case HEXGAIT_MSG_HELLO: {
            uint16_t period = get16(p + 1);
            return p[0] >= 1 && period >= HEXGAIT_REPORT_PERIOD_MIN_MS &&
                   period <= HEXGAIT_REPORT_PERIOD_MAX_MS;
        }
        case HEXGAIT_MSG_ARM: {
            uint16_t wd = get16(p);
            return wd == 0 || (wd >= HEXGAIT_WATCHDOG_MIN_MS && wd <= HEXGAIT_WATCHDOG_MAX_MS);
        }
        case HEXGAIT_MSG_DISARM: return p[0] <= HEXGAIT_DISARM_RELAX;
        case HEXGAIT_MSG_HELLO_ACK: return p[0] >= 1;
        case HEXGAIT_MSG_REPORT:
            return p[0] < (1u << HEXGAIT_TOUCH_COUNT) && get16(p + 1) <= 1023 &&
                   p[5] <= HEXGAIT_STATE_ARMED &&
                   p[6] <= (HEXGAIT_FLAG_WATCHDOG | HEXGAIT_FLAG_CLAMPED);
        default: return 1; /* POSE: any u16 (the board clamps); HEARTBEAT: no payload */
    }
}

uint8_t hg_decode_body(const uint8_t *enc, uint16_t n, uint8_t accept, hg_frame *out) {
    uint8_t body[HG_MAX_BODY];
    uint16_t len = 0;
    if (n > HG_MAX_BODY) return HG_OVERSIZE; /* a receiver never buffers that much */
    if (hg_cobs_decode(enc, n, body, &len) != 0) return HG_BAD_COBS;
    if (len < HG_HEADER_SIZE + HG_CRC_SIZE) return HG_BAD_LENGTH;
    if (hg_crc16_xmodem(0, body, (uint16_t)(len - HG_CRC_SIZE)) != get16(body + len - HG_CRC_SIZE))
        return HG_BAD_CRC;
    uint8_t type = body[0];
    int size = hg_payload_size(type);
    uint8_t board_type = (type & 0x80) != 0;
    if (size < 0 || board_type != (accept == HG_ACCEPT_BOARD_TYPES)) return HG_UNKNOWN_TYPE;
    if ((int)len - HG_HEADER_SIZE - HG_CRC_SIZE != size) return HG_BAD_LENGTH;
    const uint8_t *payload = body + HG_HEADER_SIZE;
    if (!fields_ok(type, payload)) return HG_BAD_FIELD;
    out->type = type;
    out->seq = get16(body + 1);
    out->len = (uint8_t)size;
    for (uint8_t i = 0; i < size; i++) out->payload[i] = payload[i];
    return HG_OK;
}

uint16_t hg_encode_frame(uint8_t type, uint16_t seq, const uint8_t *payload, uint8_t len,
                         uint8_t *out) {
    uint8_t body[HG_HEADER_SIZE + HG_MAX_PAYLOAD + HG_CRC_SIZE];
    body[0] = type;
    put16(body + 1, seq);
    for (uint8_t i = 0; i < len; i++) body[HG_HEADER_SIZE + i] = payload[i];
    uint16_t n = (uint16_t)(HG_HEADER_SIZE + len);
    put16(body + n, hg_crc16_xmodem(0, body, n));
    n = hg_cobs_encode(body, (uint16_t)(n + HG_CRC_SIZE), out);
    out[n++] = 0;
    return n;
}

void hg_decoder_init(hg_decoder *d) {
    uint8_t *p = (uint8_t *)d;
    for (uint16_t i = 0; i < sizeof(*d); i++) p[i] = 0;
}

static uint8_t count_bad(hg_decoder *d, uint8_t reason) {
    sat_inc(&d->count[reason]);
    sat_inc(&d->bad);
    return reason;
}

uint8_t hg_decoder_feed(hg_decoder *d, uint8_t byte, uint8_t accept, hg_frame *out) {
    if (byte != 0) {
        if (d->len < HEXGAIT_MAX_ENCODED_SIZE) {
            d->buf[d->len++] = byte;
        } else if (!d->overflowed) { /* one error for the whole over-long frame */
            d->overflowed = 1;
            return count_bad(d, HG_OVERSIZE);
        }
        return HG_NOTHING;
    }
    uint8_t len = d->len, overflowed = d->overflowed;
    d->len = 0;
    d->overflowed = 0;
    if (overflowed || len == 0) return HG_NOTHING; /* idle fill, or counted already */
    uint8_t r = hg_decode_body(d->buf, len, accept, out);
    if (r != HG_OK) return count_bad(d, r);
    sat_inc(&d->frames);
    return HG_OK;
}

/* -- the board -------------------------------------------------------------------------- */

uint8_t hg_seq_newer(uint16_t seq, uint16_t than) {
    uint16_t d = (uint16_t)(seq - than);
    return d >= 1 && d <= 0x7FFF;
}

uint16_t hg_clamp_us(uint8_t ch, uint16_t us) {
    if (us < HEXGAIT_SERVO_MIN_US[ch]) return HEXGAIT_SERVO_MIN_US[ch];
    if (us > HEXGAIT_SERVO_MAX_US[ch]) return HEXGAIT_SERVO_MAX_US[ch];
    return us;
}

uint16_t hg_sizeof(uint8_t which) {
    switch (which) {
        case 0: return sizeof(hg_board);
        case 1: return sizeof(hg_decoder);
        default: return sizeof(hg_frame);
    }
}

uint16_t hg_calibration_crc(void) {
    uint16_t crc = 0;
    for (uint8_t i = 0; i < HEXGAIT_SERVO_COUNT; i++) {
        uint8_t row[7];
        row[0] = HEXGAIT_SERVO_PIN[i];
        put16(row + 1, HEXGAIT_SERVO_MIN_US[i]);
        put16(row + 3, HEXGAIT_SERVO_MAX_US[i]);
        put16(row + 5, HEXGAIT_SAFE_US[i]);
        crc = hg_crc16_xmodem(crc, row, sizeof(row));
    }
    return crc;
}

void hg_board_init(hg_board *b) {
    uint8_t *p = (uint8_t *)b;
    for (uint16_t i = 0; i < sizeof(*b); i++) p[i] = 0;
    for (uint8_t i = 0; i < HEXGAIT_SERVO_COUNT; i++) {
        b->target_us[i] = HEXGAIT_SAFE_US[i];
        b->output_us[i] = HEXGAIT_SAFE_US[i];
    }
    b->relaxed = 1;
    b->state = HEXGAIT_STATE_RELAXED;
    b->report_period_ms = HEXGAIT_REPORT_PERIOD_DEFAULT_MS;
    b->watchdog_ms = HEXGAIT_WATCHDOG_DEFAULT_MS;
    b->watchdog_lead_ms = HEXGAIT_WATCHDOG_LEAD_MS;
    b->calibration_crc = hg_calibration_crc();
    hg_decoder_init(&b->dec);
}

static void to_safe_stance(hg_board *b) {
    b->state = HEXGAIT_STATE_SAFE_STANCE;
    for (uint8_t i = 0; i < HEXGAIT_SERVO_COUNT; i++)
        HG_ATOMIC_STORE(b->target_us[i], HEXGAIT_SAFE_US[i]);
    if (b->relaxed) { /* from relaxed the outputs start at the safe stance */
        for (uint8_t i = 0; i < HEXGAIT_SERVO_COUNT; i++)
            HG_ATOMIC_STORE(b->output_us[i], HEXGAIT_SAFE_US[i]);
        b->relaxed = 0;
    }
}

static void leave_armed(hg_board *b) {
    if (b->sessions_ended != 0xFFFF) b->sessions_ended++;
}

uint8_t hg_board_handle(hg_board *b, const hg_frame *f, uint32_t now_ms, uint8_t *tx) {
    const uint8_t *p = f->payload;
    switch (f->type) {
        case HEXGAIT_MSG_HELLO: {
            uint8_t ack[HEXGAIT_PAYLOAD_HELLO_ACK];
            ack[0] = HEXGAIT_PROTOCOL_VERSION;
            ack[1] = HG_FIRMWARE_MAJOR;
            ack[2] = HG_FIRMWARE_MINOR;
            ack[3] = HEXGAIT_SERVO_COUNT;
            ack[4] = HEXGAIT_TOUCH_COUNT;
            put16(ack + 5, f->seq);
            put16(ack + 7, b->calibration_crc);
            if (b->state == HEXGAIT_STATE_ARMED) { /* a new session never inherits the arming */
                leave_armed(b);
                to_safe_stance(b);
            }
            if (p[0] != HEXGAIT_PROTOCOL_VERSION) {
                b->hello_done = 0;
            } else {
                b->hello_done = 1;
                b->report_period_ms = get16(p + 1);
                b->next_report_ms = now_ms + b->report_period_ms;
            }
            uint8_t n = (uint8_t)hg_encode_frame(HEXGAIT_MSG_HELLO_ACK, b->tx_seq, ack,
                                                 sizeof(ack), tx);
            b->tx_seq++;
            return n;
        }
        case HEXGAIT_MSG_ARM: {
            if (!b->hello_done) return 0; /* ignored: no accepted HELLO */
            uint16_t wd = get16(p);
            b->watchdog_ms = wd ? wd : HEXGAIT_WATCHDOG_DEFAULT_MS;
            if (b->state != HEXGAIT_STATE_ARMED) {
                to_safe_stance(b);
                b->state = HEXGAIT_STATE_ARMED;
                b->last_pose_seq = f->seq;
            }
            b->flags &= (uint8_t)~HEXGAIT_FLAG_WATCHDOG;
            return 0;
        }
        case HEXGAIT_MSG_DISARM:
            if (b->state == HEXGAIT_STATE_ARMED) leave_armed(b);
            if (p[0] == HEXGAIT_DISARM_RELAX) {
                b->state = HEXGAIT_STATE_RELAXED;
                b->relaxed = 1;
            } else {
                to_safe_stance(b);
            }
            return 0;
        case HEXGAIT_MSG_POSE:
            if (b->state == HEXGAIT_STATE_ARMED && hg_seq_newer(f->seq, b->last_pose_seq)) {
                uint8_t clamped = 0;
                b->last_pose_seq = f->seq;
                for (uint8_t i = 0; i < HEXGAIT_SERVO_COUNT; i++) {
                    uint16_t want = get16(p + 2 * i);
                    uint16_t us = hg_clamp_us(i, want);
                    clamped |= us != want;
                    HG_ATOMIC_STORE(b->target_us[i], us);
                }
                if (clamped)
                    b->flags |= HEXGAIT_FLAG_CLAMPED;
                else
                    b->flags &= (uint8_t)~HEXGAIT_FLAG_CLAMPED;
            }
            return 0;
        default: /* HEARTBEAT: feeding the watchdog was all */
            (void)now_ms;
            return 0;
    }
}

uint8_t hg_board_rx(hg_board *b, uint8_t byte, uint32_t now_ms, uint8_t *tx) {
    hg_frame f;
    if (hg_decoder_feed(&b->dec, byte, HG_ACCEPT_PC_TYPES, &f) != HG_OK) return 0;
    b->last_rx_seq = f.seq;
    b->last_valid_rx_ms = now_ms; /* every valid frame feeds the watchdog */
    return hg_board_handle(b, &f, now_ms, tx);
}

uint16_t hg_watchdog_reach_ms(const hg_board *b) {
    uint16_t far = 0; /* the largest distance of an output from the safe stance (us) */
    if (!b->relaxed) {
        for (uint8_t i = 0; i < HEXGAIT_SERVO_COUNT; i++) {
            uint16_t out, safe = HEXGAIT_SAFE_US[i];
            HG_ATOMIC_LOAD(out, b->output_us[i]);
            uint16_t d = out > safe ? (uint16_t)(out - safe) : (uint16_t)(safe - out);
            if (d > far) far = d;
        }
    }
    /* whole servo periods of slew: the last step may be a part of one */
    uint32_t periods = ((uint32_t)far + HEXGAIT_SLEW_US_PER_PERIOD - 1) / HEXGAIT_SLEW_US_PER_PERIOD;
    uint32_t reach = (uint32_t)b->watchdog_lead_ms + periods * (HEXGAIT_SERVO_PERIOD_US / 1000);
    return reach > 0xFFFF ? 0xFFFF : (uint16_t)reach;
}

uint8_t hg_board_tick(hg_board *b, uint32_t now_ms) {
    /* never a limit that cannot be reached: a reach of the whole period trips at once */
    uint16_t reach = b->state == HEXGAIT_STATE_ARMED ? hg_watchdog_reach_ms(b) : 0;
    uint16_t limit = b->watchdog_ms > reach ? (uint16_t)(b->watchdog_ms - reach) : 0;
    if (b->state == HEXGAIT_STATE_ARMED && (uint32_t)(now_ms - b->last_valid_rx_ms) > limit) {
        leave_armed(b);
        to_safe_stance(b);
        b->flags |= HEXGAIT_FLAG_WATCHDOG;
        if (b->watchdog_trips != 0xFFFF) b->watchdog_trips++;
    }
    if (!b->hello_done || (int32_t)(now_ms - b->next_report_ms) < 0) return 0;
    uint32_t next = b->next_report_ms + b->report_period_ms;
    b->next_report_ms = (int32_t)(next - (now_ms + 1)) < 0 ? now_ms + 1 : next;
    return 1;
}

uint8_t hg_board_report(hg_board *b, uint8_t touch, uint16_t adc, uint32_t now_ms,
                        uint8_t *tx) {
    uint8_t r[HEXGAIT_PAYLOAD_REPORT];
    r[0] = touch & (uint8_t)((1u << HEXGAIT_TOUCH_COUNT) - 1);
    put16(r + 1, adc > 1023 ? 1023 : adc);
    put16(r + 3, b->last_rx_seq);
    r[5] = b->state;
    r[6] = b->flags;
    put16(r + 7, b->dec.bad);
    put32(r + 9, now_ms);
    uint8_t n = (uint8_t)hg_encode_frame(HEXGAIT_MSG_REPORT, b->tx_seq, r, sizeof(r), tx);
    b->tx_seq++;
    return n;
}

uint16_t hg_servo_next_us(hg_board *b, uint8_t ch) {
    if (b->relaxed) return HEXGAIT_RELAXED_PULSE_US;
    uint16_t out = b->output_us[ch], target = b->target_us[ch];
    const uint16_t step = HEXGAIT_SLEW_US_PER_PERIOD;
    if (target > out)
        out = (uint16_t)(target - out > step ? out + step : target);
    else
        out = (uint16_t)(out - target > step ? out - step : target);
    b->output_us[ch] = out;
    return out;
}

void hg_board_servo_period(hg_board *b) {
    for (uint8_t i = 0; i < HEXGAIT_SERVO_COUNT; i++) (void)hg_servo_next_us(b, i);
}

/* -- sensors ---------------------------------------------------------------------------- */

uint8_t hg_touch_update(hg_touch_debounce *t, uint8_t raw) {
    for (uint8_t i = 0; i < HEXGAIT_TOUCH_COUNT; i++) {
        uint8_t bit = (uint8_t)(1u << i);
        if ((raw ^ t->stable) & bit) {
            if (++t->count[i] >= HEXGAIT_TOUCH_DEBOUNCE_SAMPLES) {
                t->stable ^= bit;
                t->count[i] = 0;
            }
        } else {
            t->count[i] = 0;
        }
    }
    return t->stable;
}

uint16_t hg_median_u16(const uint16_t *values, uint8_t n) {
    uint16_t v[16];
    if (n == 0) return 0;
    if (n > 16) n = 16;
    for (uint8_t i = 0; i < n; i++) { /* insertion sort: n is 5 */
        uint16_t x = values[i];
        uint8_t j = i;
        while (j > 0 && v[j - 1] > x) {
            v[j] = v[j - 1];
            j--;
        }
        v[j] = x;
    }
    return v[n / 2];
}
