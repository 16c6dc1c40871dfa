/* hexgait_sim: the compiled hexgait_bridge firmware ELF on an emulated ATmega2560 at
 * 16 MHz (simavr), its radio UART bridged to a pty (by this program), for the
 * end-to-end tests (tests/test_firmware_emulated.py) and for rehearsing `hexgait
 * run-robot --port <pty>` without a board.
 *
 *   hexgait_sim FIRMWARE.elf [--uart N] [--log DIR] [--speed X] [--link PATH]
 *                            [--seconds S] [--lockstep]
 *
 *   --uart N     the UART the firmware talks on (default 1: Serial1, as the XBee)
 *   --log DIR    write pulses.csv, rx.csv, tx.csv and events.csv there (emulated cycles)
 *   --speed X    emulated seconds per wall second (default 1: real time, so a PC talking
 *                to the pty at its own pace sees a board at the right pace); 0: as fast
 *                as the host can (faster than real time)
 *   --link PATH  also make a symlink PATH to the pty
 *   --seconds S  stop after S emulated seconds (default: never)
 *   --lockstep   no pty and no clock of its own: the emulation stands still until a `run`
 *                command moves it, and the UART's bytes come and go on standard input and
 *                output (`rx`, the answer to `run`). For a caller that locks emulated time
 *                to its own (hexgait.hardware.virtual.firmware: the board of the MuJoCo
 *                body, cycles per control chunk of the physics).
 *
 * Standard output: simavr's own chatter, and lines starting with "@ " that answer the
 * commands read from standard input, one per line:
 *   touch MASK   bit i set: foot hexgait.names.LEGS[i] touches (drives the touch pins)
 *   adc VALUE    the distance sensor's pin at the voltage that reads VALUE (0-1023)
 *   mv MILLIVOLTS  the distance sensor's pin at this voltage (0-5000; what `adc` sets too)
 *   rx HEX       bytes for the firmware's UART (hex, 2 digits a byte), queued behind the
 *                pty's and fed at the link's byte rate as they are
 *   run CYCLE    emulate up to the absolute cycle CYCLE (at once, whatever --speed), then
 *                answer "@ run <cycle> <tx> <widths> <delimiters> <queued>": <tx> the bytes
 *                the firmware wrote to its UART since the last `run` (hex; "-" none),
 *                <widths> 12 comma-separated widths in cycles of the last completed pulse
 *                of each servo channel (0: none yet), <delimiters> the cycles at which the
 *                frame delimiters (0x00) fed since the last `run` reached the UART ("-"
 *                none), <queued> the bytes still waiting to be fed (of 65536)
 *   time         the emulated cycle count
 *   sync         flush the logs
 *   quit         stop (also on end of input, SIGINT or SIGTERM)
 * Every other answer is "@ <command> <cycle>" with the emulated cycle at which it took
 * effect.
 * The first line is "@ pty <path>" ("@ pty -" with --lockstep); the last one "@ exit cycles=... max_lag_ms=...
 * pty_in=... uart_in=..." (bytes read from the pty, bytes fed into the UART).
 *
 * Logs (all times in emulated cycles at 16 MHz):
 *   pulses.csv  ch,rise,width     one row per completed pulse on a servo pin
 *   rx.csv      fed,delivered,byte   a byte put on the firmware's RX line, and the cycle
 *                                    its receive interrupt was raised (the byte in UDR)
 *   tx.csv      cycle,byte        a byte the firmware wrote to its UART
 *   events.csv  cycle,kind,value  touch, adc and mv changes; lag_ms: a new largest lag behind
 *                                 the wall clock (the host was too busy), over 20 ms
 *
 * The pty: this program opens it and moves the bytes itself, in simavr's thread (no
 * libsimavrparts uart_pty: simavr 1.6's stops moving PC-to-board bytes for good once its
 * 512-byte buffer fills while the board is silent). Every 0.5 ms of emulated time the loop
 * reads what the PC wrote (only as much as the queue has room for: the rest waits in the
 * pty, and a PC that writes faster than the link blocks, as on a serial port) and writes
 * what the firmware sent. A cycle timer moves queued bytes into the UART at the link's byte
 * rate, as a wire would, so that each byte's arrival has an emulated time, and only while
 * the UART can take one (its XON/XOFF flow-control IRQs): no PC-to-board byte is dropped.
 * Other threads: only the one reading commands from standard input. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <pty.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "avr_adc.h"
#include "avr_ioport.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_interrupts.h"
#include "sim_irq.h"
#include "sim_time.h"

#include "hexgait_config.h"

#define FREQ 16000000ULL

/* Arduino Mega 2560 digital pin -> port letter and bit (variants/mega/pins_arduino.h) */
static const struct { char port; uint8_t bit; } MEGA_PINS[70] = {
    {'E',0}, {'E',1}, {'E',4}, {'E',5}, {'G',5}, {'E',3}, {'H',3}, {'H',4}, {'H',5}, {'H',6},
    {'B',4}, {'B',5}, {'B',6}, {'B',7}, {'J',1}, {'J',0}, {'H',1}, {'H',0}, {'D',3}, {'D',2},
    {'D',1}, {'D',0}, {'A',0}, {'A',1}, {'A',2}, {'A',3}, {'A',4}, {'A',5}, {'A',6}, {'A',7},
    {'C',7}, {'C',6}, {'C',5}, {'C',4}, {'C',3}, {'C',2}, {'C',1}, {'C',0}, {'D',7}, {'G',2},
    {'G',1}, {'G',0}, {'L',7}, {'L',6}, {'L',5}, {'L',4}, {'L',3}, {'L',2}, {'L',1}, {'L',0},
    {'B',3}, {'B',2}, {'B',1}, {'B',0}, {'F',0}, {'F',1}, {'F',2}, {'F',3}, {'F',4}, {'F',5},
    {'F',6}, {'F',7}, {'K',0}, {'K',1}, {'K',2}, {'K',3}, {'K',4}, {'K',5}, {'K',6}, {'K',7},
};
/* receive-complete interrupt vector of USART0..3 on the ATmega2560 */
static const uint8_t RX_VECTOR[4] = {25, 36, 51, 54};

static avr_t *avr;
static char uart_name = '1';
static uint64_t byte_cycles;
static int pty_master = -1, pty_slave = -1;
static char pty_name[256];

static FILE *f_pulses, *f_rx, *f_tx, *f_events;
static int lockstep;

/* -- pty -> firmware: read from the pty when there is room, fed at the byte rate ----------- */
#define QSIZE 65536
static uint8_t q_buf[QSIZE];
static unsigned q_head, q_tail;
static uint64_t pty_in_total; /* bytes read from the pty */

/* bytes fed into the UART, waiting for their receive interrupt */
#define FEDSIZE 256
static struct { uint64_t cycle; uint8_t byte; } fed[FEDSIZE];
static unsigned fed_head, fed_tail;
/* the UART takes a byte: its receiver is enabled and its fifo not full. simavr raises XON
 * (repeatedly) when the receiver is on and its fifo empty, XOFF=1 when the fifo is full or
 * the receiver is switched off; before setup() enables it, nothing is fed. */
static int uart_ready;

static void pty_read(void) {
    while (q_head - q_tail < QSIZE) {
        unsigned at = q_head % QSIZE, room = QSIZE - (q_head - q_tail);
        unsigned n = room < QSIZE - at ? room : QSIZE - at;
        ssize_t r = read(pty_master, q_buf + at, n);
        if (r <= 0) break; /* EAGAIN: nothing more for now */
        q_head += (unsigned)r;
        pty_in_total += (uint64_t)r;
    }
}

static avr_cycle_count_t feed_timer(struct avr_t *a, avr_cycle_count_t when, void *param) {
    (void)param;
    if (uart_ready && fed_head - fed_tail < FEDSIZE && q_head != q_tail) {
        uint8_t byte = q_buf[q_tail++ % QSIZE];
        fed[fed_head % FEDSIZE].cycle = a->cycle;
        fed[fed_head % FEDSIZE].byte = byte;
        fed_head++;
        avr_raise_irq(avr_io_getirq(a, AVR_IOCTL_UART_GETIRQ(uart_name), UART_IRQ_INPUT), byte);
    }
    return when + byte_cycles;
}

static void uart_xon(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq; (void)param;
    if (value) uart_ready = 1;
}

static void uart_xoff(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq; (void)param;
    if (value) uart_ready = 0;
}

/* the cycles at which fed delimiters reached the UART, since the last `run` answer */
#define DSIZE 4096
static uint64_t delim_at[DSIZE];
static unsigned delim_n;

static void rx_interrupt(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq; (void)param;
    if (!value || fed_tail == fed_head) return;
    unsigned k = fed_tail++ % FEDSIZE;
    if (fed[k].byte == 0 && delim_n < DSIZE) delim_at[delim_n++] = avr->cycle;
    if (f_rx) fprintf(f_rx, "%llu,%llu,%u\n", (unsigned long long)fed[k].cycle,
                      (unsigned long long)avr->cycle, fed[k].byte);
}

/* -- firmware -> pty: written as soon as the pty takes them. Bytes nobody reads are dropped,
 * as a radio would, once the pty and this buffer are full: the board never waits. -------- */
#define OSIZE 4096
static uint8_t o_buf[OSIZE];
static unsigned o_head, o_tail;

static void from_uart(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq; (void)param;
    if (f_tx) fprintf(f_tx, "%llu,%u\n", (unsigned long long)avr->cycle, value & 0xFF);
    if (o_head - o_tail < OSIZE) o_buf[o_head++ % OSIZE] = (uint8_t)value;
}

static void pty_write(void) {
    while (o_head != o_tail) {
        unsigned at = o_tail % OSIZE, have = o_head - o_tail;
        unsigned n = have < OSIZE - at ? have : OSIZE - at;
        ssize_t w = write(pty_master, o_buf + at, n);
        if (w <= 0) break; /* EAGAIN: the pty is full, try again later */
        o_tail += (unsigned)w;
    }
}

/* -- servo pins ----------------------------------------------------------------------- */
static uint64_t rise[HEXGAIT_SERVO_COUNT];
static uint8_t level[HEXGAIT_SERVO_COUNT];
static uint64_t last_width[HEXGAIT_SERVO_COUNT]; /* cycles; 0: no pulse completed yet */

static void servo_pin(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    int ch = (int)(intptr_t)param;
    uint8_t v = value & 1;
    if (v == level[ch]) return;
    level[ch] = v;
    if (v) {
        rise[ch] = avr->cycle;
    } else if (rise[ch]) {
        last_width[ch] = avr->cycle - rise[ch];
        if (f_pulses)
            fprintf(f_pulses, "%d,%llu,%llu\n", ch, (unsigned long long)rise[ch],
                    (unsigned long long)last_width[ch]);
    }
}

/* -- inputs --------------------------------------------------------------------------- */
static void set_touch(unsigned mask) {
    /* per port: which bits the switches drive, and to what */
    char ports[HEXGAIT_TOUCH_COUNT];
    int nports = 0;
    for (int i = 0; i < HEXGAIT_TOUCH_COUNT; i++) {
        char p = MEGA_PINS[HEXGAIT_TOUCH_PIN[i]].port;
        if (!memchr(ports, p, (size_t)nports)) ports[nports++] = p;
    }
    for (int k = 0; k < nports; k++) {
        avr_ioport_external_t ext = {0};
        for (int i = 0; i < HEXGAIT_TOUCH_COUNT; i++) {
            if (MEGA_PINS[HEXGAIT_TOUCH_PIN[i]].port != ports[k]) continue;
            uint8_t bit = MEGA_PINS[HEXGAIT_TOUCH_PIN[i]].bit;
            int touching = (mask >> i) & 1;
            int high = HEXGAIT_TOUCH_ACTIVE_LOW ? !touching : touching;
            ext.mask |= (uint8_t)(1u << bit);
            if (high) ext.value |= (uint8_t)(1u << bit);
        }
        avr_ioctl(avr, AVR_IOCTL_IOPORT_SET_EXTERNAL(ports[k]), &ext);
    }
    for (int i = 0; i < HEXGAIT_TOUCH_COUNT; i++) {
        int touching = (mask >> i) & 1;
        int high = HEXGAIT_TOUCH_ACTIVE_LOW ? !touching : touching;
        char port = MEGA_PINS[HEXGAIT_TOUCH_PIN[i]].port;
        uint8_t bit = MEGA_PINS[HEXGAIT_TOUCH_PIN[i]].bit;
        avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), bit), (uint32_t)high);
    }
    if (f_events) fprintf(f_events, "%llu,touch,%u\n", (unsigned long long)avr->cycle, mask);
}

static void set_mv(unsigned mv) {
    avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ,
                                ADC_IRQ_ADC0 + HEXGAIT_DISTANCE_ADC_PIN), mv);
}

static void log_mv(unsigned mv) {
    if (f_events) fprintf(f_events, "%llu,mv,%u\n", (unsigned long long)avr->cycle, mv);
}

static void set_adc(unsigned value) {
    /* the lowest millivolt count simavr converts to `value` (it floors mV * 1023 / AVCC) */
    uint32_t mv = 0;
    while (mv < avr->avcc && (uint64_t)mv * 0x3FF / avr->avcc < value) mv++;
    set_mv(mv);
    if (f_events) fprintf(f_events, "%llu,adc,%u\n", (unsigned long long)avr->cycle, value);
}

/* bytes for the UART from a hex string, behind whatever the pty queued */
static int queue_hex(const char *hex) {
    while (*hex == ' ') hex++;
    int n = 0;
    for (;;) {
        unsigned byte;
        if (hex[0] == 0 || hex[0] == '\n' || hex[0] == '\r') return n;
        if (sscanf(hex, "%2x", &byte) != 1 || !hex[1]) return -1;
        if (q_head - q_tail >= QSIZE) return -1;
        q_buf[q_head++ % QSIZE] = (uint8_t)byte;
        hex += 2;
        n++;
    }
}

static void run_to(uint64_t cycle);

/* -- commands from stdin -------------------------------------------------------------- */
static pthread_mutex_t cmd_lock = PTHREAD_MUTEX_INITIALIZER;
#define LINE_MAX_LEN 8192
static char cmd_line[64][LINE_MAX_LEN];
static unsigned cmd_head, cmd_tail;
static volatile int input_closed;
static volatile sig_atomic_t stop_requested;

static void on_signal(int sig) {
    (void)sig;
    stop_requested = 1;
}

static void *stdin_thread(void *arg) {
    (void)arg;
    static char line[LINE_MAX_LEN];
    while (fgets(line, sizeof(line), stdin)) {
        pthread_mutex_lock(&cmd_lock);
        if (cmd_head - cmd_tail < 64) {
            memcpy(cmd_line[cmd_head % 64], line, sizeof(line));
            cmd_head++;
        }
        pthread_mutex_unlock(&cmd_lock);
    }
    input_closed = 1;
    return NULL;
}

static void flush_logs(void) {
    FILE *all[] = {f_pulses, f_rx, f_tx, f_events};
    for (unsigned i = 0; i < 4; i++)
        if (all[i]) fflush(all[i]);
}

/* the answer to `run`: what the firmware sent, the pulse widths, the delimiters' arrival */
static void answer_run(void) {
    static char out[2 * OSIZE + DSIZE * 21 + 512];
    size_t at = (size_t)sprintf(out, "@ run %llu ", (unsigned long long)avr->cycle);
    if (o_head == o_tail) out[at++] = '-';
    while (o_head != o_tail) at += (size_t)sprintf(out + at, "%02x", o_buf[o_tail++ % OSIZE]);
    for (int i = 0; i < HEXGAIT_SERVO_COUNT; i++)
        at += (size_t)sprintf(out + at, "%c%llu", i ? ',' : ' ',
                              (unsigned long long)last_width[i]);
    out[at++] = ' ';
    if (!delim_n) out[at++] = '-';
    for (unsigned i = 0; i < delim_n; i++)
        at += (size_t)sprintf(out + at, "%s%llu", i ? "," : "", (unsigned long long)delim_at[i]);
    delim_n = 0;
    at += (size_t)sprintf(out + at, " %u", q_head - q_tail);
    out[at++] = '\n';
    fwrite(out, 1, at, stdout);
}

/* one command line; returns 0 to quit */
static int run_command(const char *line) {
    unsigned long long now = (unsigned long long)avr->cycle;
    unsigned v;
    unsigned long long c;
    if (sscanf(line, "touch %i", &v) == 1) {
        set_touch(v);
        printf("@ touch %llu\n", now);
    } else if (sscanf(line, "adc %u", &v) == 1) {
        set_adc(v);
        printf("@ adc %llu\n", now);
    } else if (sscanf(line, "mv %u", &v) == 1) {
        set_mv(v);
        log_mv(v);
        printf("@ mv %llu\n", now);
    } else if (!strncmp(line, "rx ", 3)) {
        int n = queue_hex(line + 3);
        if (n < 0) printf("@ error rx: not hex bytes, or the queue is full\n");
        else printf("@ rx %llu\n", now);
    } else if (sscanf(line, "run %llu", &c) == 1) {
        run_to(c);
        answer_run();
    } else if (!strncmp(line, "time", 4)) {
        printf("@ time %llu\n", now);
    } else if (!strncmp(line, "sync", 4)) {
        flush_logs();
        printf("@ sync %llu\n", now);
    } else if (!strncmp(line, "quit", 4)) {
        return 0;
    } else {
        printf("@ error unknown command: %s", line);
    }
    fflush(stdout);
    return 1;
}

/* the commands the stdin thread queued; returns 0 to quit */
static int run_commands(void) {
    for (;;) {
        static char line[LINE_MAX_LEN];
        pthread_mutex_lock(&cmd_lock);
        int have = cmd_head != cmd_tail;
        if (have) {
            memcpy(line, cmd_line[cmd_tail % 64], sizeof(line));
            cmd_tail++;
        }
        pthread_mutex_unlock(&cmd_lock);
        if (!have) return !input_closed;
        if (!run_command(line)) return 0;
    }
}

static int cpu_state = cpu_Running;

/* emulate up to `cycle` (lockstep) */
static void run_to(uint64_t cycle) {
    while (avr->cycle < cycle && cpu_state != cpu_Done && cpu_state != cpu_Crashed)
        cpu_state = avr_run(avr);
}

static double wall_now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

static FILE *open_log(const char *dir, const char *name, const char *header) {
    char path[4096];
    snprintf(path, sizeof(path), "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    if (!f) {
        fprintf(stderr, "hexgait_sim: cannot write %s: %s\n", path, strerror(errno));
        exit(2);
    }
    fprintf(f, "%s\n", header);
    return f;
}

static void usage(void) {
    fprintf(stderr, "usage: hexgait_sim FIRMWARE.elf [--uart N] [--log DIR] [--speed X] "
                    "[--link PATH] [--seconds S] [--lockstep]\n");
    exit(2);
}

int main(int argc, char **argv) {
    const char *elf = NULL, *log_dir = NULL, *link_path = NULL;
    double speed = 1.0, seconds = 0.0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--uart") && i + 1 < argc) uart_name = argv[++i][0];
        else if (!strcmp(argv[i], "--log") && i + 1 < argc) log_dir = argv[++i];
        else if (!strcmp(argv[i], "--speed") && i + 1 < argc) speed = atof(argv[++i]);
        else if (!strcmp(argv[i], "--link") && i + 1 < argc) link_path = argv[++i];
        else if (!strcmp(argv[i], "--seconds") && i + 1 < argc) seconds = atof(argv[++i]);
        else if (!strcmp(argv[i], "--lockstep")) lockstep = 1;
        else if (argv[i][0] == '-' || elf) usage();
        else elf = argv[i];
    }
    if (!elf || uart_name < '0' || uart_name > '3') usage();

    elf_firmware_t fw;
    memset(&fw, 0, sizeof(fw));
    if (elf_read_firmware(elf, &fw) != 0) {
        fprintf(stderr, "hexgait_sim: cannot read %s\n", elf);
        return 2;
    }
    avr = avr_make_mcu_by_name("atmega2560");
    if (!avr) {
        fprintf(stderr, "hexgait_sim: simavr has no atmega2560\n");
        return 2;
    }
    avr_init(avr);
    avr_load_firmware(avr, &fw);
    avr->frequency = (uint32_t)FREQ;
    avr->vcc = avr->avcc = avr->aref = 5000;
    avr->log = LOG_ERROR;
    /* one byte on the wire: start, 8 data, stop at the link's baud */
    byte_cycles = FREQ * 10 / HEXGAIT_LINK_BAUD;

    if (log_dir) {
        f_pulses = open_log(log_dir, "pulses.csv", "ch,rise,width");
        f_rx = open_log(log_dir, "rx.csv", "fed,delivered,byte");
        f_tx = open_log(log_dir, "tx.csv", "cycle,byte");
        f_events = open_log(log_dir, "events.csv", "cycle,kind,value");
    }

    /* the UART: no stdio dump, no polling sleep; its output to the pty, the pty's input
     * fed to it at the byte rate while it can take a byte */
    uint32_t flags = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS(uart_name), &flags);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(uart_name), UART_IRQ_OUTPUT),
                            from_uart, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(uart_name), UART_IRQ_OUT_XON),
                            uart_xon, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(uart_name), UART_IRQ_OUT_XOFF),
                            uart_xoff, NULL);
    avr_irq_t *rx_irq = avr_get_interrupt_irq(avr, RX_VECTOR[uart_name - '0']);
    if (rx_irq) avr_irq_register_notify(rx_irq + AVR_INT_IRQ_PENDING, rx_interrupt, NULL);
    avr_cycle_timer_register(avr, byte_cycles, feed_timer, NULL);

    /* The pty, raw. A pty whose slave side was opened and closed again reads as EIO: the
     * slave descriptor stays open for the whole run (never read from), so a PC can open and
     * close the port as often as it likes. None in lockstep: the UART's bytes go through
     * standard input and output. */
    if (lockstep) {
        strcpy(pty_name, "-");
    } else if (openpty(&pty_master, &pty_slave, pty_name, NULL, NULL) < 0) {
        fprintf(stderr, "hexgait_sim: cannot create a pty: %s\n", strerror(errno));
        return 2;
    } else {
        struct termios tio;
        tcgetattr(pty_slave, &tio);
        cfmakeraw(&tio);
        tcsetattr(pty_slave, TCSANOW, &tio);
        fcntl(pty_master, F_SETFL, fcntl(pty_master, F_GETFL) | O_NONBLOCK);
        fcntl(pty_slave, F_SETFL, fcntl(pty_slave, F_GETFL) | O_NONBLOCK);
    }
    if (link_path && !lockstep) {
        unlink(link_path);
        if (symlink(pty_name, link_path) != 0)
            fprintf(stderr, "hexgait_sim: cannot link %s: %s\n", link_path, strerror(errno));
    }

    for (int i = 0; i < HEXGAIT_SERVO_COUNT; i++) {
        uint8_t pin = HEXGAIT_SERVO_PIN[i];
        avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(MEGA_PINS[pin].port),
                                              MEGA_PINS[pin].bit),
                                servo_pin, (void *)(intptr_t)i);
    }
    set_touch(0);
    set_adc(0);

    printf("@ pty %s\n", pty_name);
    fflush(stdout);
    signal(SIGINT, on_signal); /* stop cleanly: flush the logs, remove the link */
    signal(SIGTERM, on_signal);
    double wall0 = wall_now(), last_flush = wall0, max_lag = 0.0;
    if (lockstep) {
        /* the caller's clock: nothing moves between its commands */
        static char line[LINE_MAX_LEN];
        while (!stop_requested && fgets(line, sizeof(line), stdin) && run_command(line)) {
            if (cpu_state == cpu_Done || cpu_state == cpu_Crashed) break;
            double wall = wall_now();
            if (wall - last_flush > 0.5) {
                flush_logs();
                last_flush = wall;
            }
        }
        flush_logs();
        printf("@ exit cycles=%llu wall_s=%.3f max_lag_ms=0.0 state=%d pty_in=0 uart_in=%u\n",
               (unsigned long long)avr->cycle, wall_now() - wall0, cpu_state, fed_head);
        fflush(stdout);
        _exit(cpu_state == cpu_Crashed ? 1 : 0);
    }
    pthread_t reader;
    pthread_create(&reader, NULL, stdin_thread, NULL);

    uint64_t end = seconds > 0 ? (uint64_t)(seconds * (double)FREQ) : UINT64_MAX;
    uint64_t next_check = 0;
    int state = cpu_Running;
    while (avr->cycle < end) {
        state = cpu_state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed) break;
        if (avr->cycle < next_check) continue;
        next_check = avr->cycle + FREQ / 2000; /* every 0.5 ms of emulated time */
        pty_read();
        pty_write();
        if (!run_commands() || stop_requested) break;
        double wall = wall_now();
        if (speed > 0) {
            double ahead = (double)avr->cycle / (double)FREQ / speed - (wall - wall0);
            if (ahead > 0.001) {
                struct timespec ts = {0, (long)(ahead * 1e9)};
                nanosleep(&ts, NULL);
            } else if (-ahead > max_lag) {
                max_lag = -ahead;
                if (max_lag > 0.02 && f_events)
                    fprintf(f_events, "%llu,lag_ms,%.0f\n", (unsigned long long)avr->cycle,
                            max_lag * 1000.0);
            }
        }
        if (wall - last_flush > 0.1) {
            flush_logs();
            last_flush = wall;
        }
    }
    flush_logs();
    printf("@ exit cycles=%llu wall_s=%.3f max_lag_ms=%.1f state=%d pty_in=%llu uart_in=%u\n",
           (unsigned long long)avr->cycle, wall_now() - wall0, max_lag * 1000.0, state,
           (unsigned long long)pty_in_total, fed_head);
    fflush(stdout);
    if (link_path) unlink(link_path);
    close(pty_slave);
    close(pty_master);
    _exit(state == cpu_Crashed ? 1 : 0); /* the stdin thread may still be blocked in fgets */
}
