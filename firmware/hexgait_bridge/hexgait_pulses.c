/* hexgait_pulses.c: see hexgait_pulses.h.
 *
 * One 16-bit timer (Timer1, counting F_CPU / 8: 0.5 us a tick, free running) and its
 * compare A interrupt serve both channel groups (HEXGAIT_SERVO_GROUP). A group's period is
 * split into one slot per channel (20 ms / 6 = 3.33 ms, longer than any pulse): a channel's
 * pulse starts exactly one period after its last one, whatever the widths. Group 1's
 * slots start half a slot after group 0's. Every edge's tick is computed from the period's
 * start, never from the moment an interrupt ran, so latency does not accumulate.
 *
 * Precision: the compare is set LEAD_TICKS (24 us) before the next edge of either group.
 * The handler asks the core for the width of a slot that is about to start (the slew
 * step, once per period per channel: the newest target goes out), waits, interrupts off,
 * for the timer to reach the edge's tick, writes the port, and when the other group's
 * edge is near writes that one too before any bookkeeping. An edge is thus exact to a few
 * cycles unless other handlers kept the interrupt out for most of the lead (the Arduino
 * core's UART and millis handlers take about 5 us each). A new target is on the pin at
 * the channel's next pulse: within one period, plus that pulse. Cost: up to 24 us of
 * waiting per edge, 24 edges per 20 ms (3 % of the CPU); other interrupts wait ~30 us. */
#include "hexgait_pulses.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#if F_CPU != 16000000UL
#error "the pulse generator counts 0.5 us ticks at 16 MHz"
#endif

#define TICKS_PER_US 2u
#define PERIOD_TICKS ((uint16_t)(HEXGAIT_SERVO_PERIOD_US * TICKS_PER_US))
#define LEAD_TICKS ((uint16_t)(24 * TICKS_PER_US))
/* an edge this near is done in the same interrupt; farther ones get their own */
#define NEAR_TICKS ((uint16_t)(LEAD_TICKS + 40 * TICKS_PER_US))

typedef struct hg_group {
    uint8_t ch[HEXGAIT_SERVO_COUNT]; /* the group's channels, in channel order */
    uint8_t n;
    uint8_t idx;                     /* the slot running or next: channel ch[idx] */
    uint8_t high;                    /* the slot's pulse is on its pin */
    uint8_t stale;                   /* the slot's width is still to be asked for */
    volatile uint8_t *port;          /* the slot's pin (0: no pulse in this slot) */
    uint8_t mask;
    uint16_t ticks;                  /* the slot's pulse width */
    uint16_t edge;                   /* tick of the group's next edge */
    uint16_t period_start;           /* tick at which slot 0 of this period begins */
    uint16_t slot_at[HEXGAIT_SERVO_COUNT + 1]; /* slot starts after period_start */
    volatile uint16_t periods;
} hg_group;

static hg_board *g_board;
static volatile uint8_t *g_port[HEXGAIT_SERVO_COUNT];
static uint8_t g_mask[HEXGAIT_SERVO_COUNT];
static hg_group g_group[HG_GROUP_COUNT];

/* The width of the slot's channel, asked of the core now (once per period). */
static void precompute(hg_group *g) {
    uint8_t c = g->ch[g->idx];
    uint16_t us = hg_servo_next_us(g_board, c);
    g->port = us ? g_port[c] : 0;
    g->mask = g_mask[c];
    g->ticks = (uint16_t)(us * TICKS_PER_US);
    g->stale = 0;
}

#define ALWAYS_INLINE static inline __attribute__((always_inline))

/* The group whose edge comes first (edges are never more than a slot ahead). */
ALWAYS_INLINE hg_group *earliest(void) {
    if (!g_group[1].n) return &g_group[0];
    if (!g_group[0].n) return &g_group[1];
    return (int16_t)(g_group[1].edge - g_group[0].edge) < 0 ? &g_group[1] : &g_group[0];
}

/* Wait for the group's edge, then write it: the pulse rises or falls. */
ALWAYS_INLINE void edge_write(hg_group *g) {
    volatile uint8_t *port = g->port;
    if (!port) return; /* an empty slot (no pulse while relaxed, if so built) */
    uint8_t mask = g->mask, keep = (uint8_t)~mask, high = g->high;
    uint16_t edge = g->edge;
    while ((int16_t)(TCNT1 - edge) < 0) {
    }
    if (high)
        *port &= keep;
    else
        *port |= mask;
}

/* After the edge: the pulse's end, or the next slot. */
ALWAYS_INLINE void edge_advance(hg_group *g) {
    if (g->port && !g->high) {
        g->high = 1;
        g->edge = (uint16_t)(g->edge + g->ticks);
        return;
    }
    g->high = 0;
    uint8_t next = (uint8_t)(g->idx + 1);
    g->edge = (uint16_t)(g->period_start + g->slot_at[next]);
    if (next == g->n) {
        next = 0;
        g->period_start = (uint16_t)(g->period_start + PERIOD_TICKS);
        g->periods++;
    }
    g->idx = next;
    g->stale = 1;
}

ISR(TIMER1_COMPA_vect) {
    hg_group *g;
    for (;;) {
        hg_group *a = earliest();
        hg_group *b = a == &g_group[0] ? &g_group[1] : &g_group[0];
        /* the other group's edge right after this one: written at once, bookkeeping after */
        uint8_t both = b->n && (uint16_t)(b->edge - a->edge) < NEAR_TICKS;
        /* a slot's width is asked for just before its pulse: the newest target goes out */
        if (a->stale) precompute(a);
        if (both && b->stale) precompute(b);
        edge_write(a);
        if (both) edge_write(b);
        edge_advance(a);
        if (both) edge_advance(b);
        g = earliest();
        uint16_t ahead = (uint16_t)(g->edge - TCNT1);
        if (ahead > NEAR_TICKS && ahead < 0x8000) break; /* else near, or late: do it now */
    }
    g = earliest();
    uint16_t fire = (uint16_t)(g->edge - LEAD_TICKS);
    OCR1A = fire;
    uint16_t wait = (uint16_t)(fire - TCNT1);
    if (wait < 4 || wait > PERIOD_TICKS) OCR1A = (uint16_t)(TCNT1 + 4); /* never in the past */
}

void hg_pulses_start(hg_board *board, volatile uint8_t *const ports[HEXGAIT_SERVO_COUNT],
                     const uint8_t masks[HEXGAIT_SERVO_COUNT]) {
    uint8_t sreg = SREG;
    cli();
    g_board = board;
    for (uint8_t i = 0; i < HEXGAIT_SERVO_COUNT; i++) {
        g_port[i] = ports[i];
        g_mask[i] = masks[i];
    }
    /* normal mode, clock / 8, from 0 (the Arduino core set it up for analogWrite) */
    TCCR1A = 0;
    TCCR1B = (uint8_t)(1 << CS11);
    TCNT1 = 0;
    for (uint8_t k = 0; k < HG_GROUP_COUNT; k++) {
        hg_group *g = &g_group[k];
        g->n = 0;
        for (uint8_t i = 0; i < HEXGAIT_SERVO_COUNT; i++)
            if (HEXGAIT_SERVO_GROUP[i] == k) g->ch[g->n++] = i;
        g->idx = 0;
        g->high = 0;
        g->periods = 0;
        for (uint8_t s = 0; s <= g->n; s++)
            g->slot_at[s] = (uint16_t)((uint32_t)PERIOD_TICKS * s / (g->n ? g->n : 1));
        /* group 1 half a slot after group 0, so that their rising edges never meet */
        g->period_start = (uint16_t)(HEXGAIT_SERVO_FRAME_START_US * TICKS_PER_US +
                                     (k ? PERIOD_TICKS / (g->n ? g->n : 1) / 2 : 0));
        g->edge = g->period_start;
        if (g->n) precompute(g);
    }
    OCR1A = (uint16_t)(earliest()->edge - LEAD_TICKS);
    TIFR1 = (uint8_t)(1 << OCF1A);
    if (g_group[0].n || g_group[1].n) TIMSK1 = (uint8_t)(1 << OCIE1A);
    SREG = sreg;
}

uint16_t hg_pulses_periods(uint8_t group) {
    uint8_t sreg = SREG;
    cli();
    uint16_t n = g_group[group].periods;
    SREG = sreg;
    return n;
}
