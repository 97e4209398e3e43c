/* Bridge to a rig controller over UDP (the protocol is in readme.md). Once per communication step, at its
 * end, the command held over the step is sent with the step's sequence number, and the reply with the same
 * number carries the measurements at the end of the step. A timeout, or a reply for another step (a packet
 * lost or duplicated), is an FMU error: the run stops there, cleanly. */
#define _POSIX_C_SOURCE 200112L
#include <arpa/inet.h>
#include <errno.h>
#include <math.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdint.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "runtime.h"

#define MAGIC 0x53485452u /* "RTHS" little-endian */
enum { COMMAND_SIZE = 36, REPLY_SIZE = 40 };
enum { KIND_END = 2 }; /* a command of this kind ends the run (not answered): the rig comes to rest */

typedef struct {
    bool open;
    int socket;
    uint32_t sequence;
} Link;
const size_t model_state_size = sizeof(Link);

static void put_u32(unsigned char *p, uint32_t v) { for (int i = 0; i < 4; i++) p[i] = (unsigned char)(v >> (8 * i)); }
static uint32_t get_u32(const unsigned char *p) {
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static void put_f64(unsigned char *p, double v) {
    uint64_t u;
    memcpy(&u, &v, 8);
    for (int i = 0; i < 8; i++) p[i] = (unsigned char)(u >> (8 * i));
}
static double get_f64(const unsigned char *p) {
    uint64_t u = 0;
    for (int i = 0; i < 8; i++) u |= (uint64_t)p[i] << (8 * i);
    double v;
    memcpy(&v, &u, 8);
    return v;
}

static void put_command(unsigned char *out, uint32_t sequence, uint32_t kind, double t, double h, double command) {
    put_u32(out, MAGIC);
    put_u32(out + 4, sequence);
    put_u32(out + 8, kind);
    put_f64(out + 12, t);
    put_f64(out + 20, h);
    put_f64(out + 28, command);
}

static double command_of(Instance *c) { return INT(command_input) == 1 ? R(u) : R(y_gc); }

/* Freed (or initialised again) after a run: tell the rig the run is over, so that it does not wait for a
 * heartbeat that will not come; a rig that misses this datagram ramps down on the heartbeat all the same. */
void model_free(Instance *c) {
    Link *link = MODEL(Link);
    if (link->open && link->sequence > 0) {
        unsigned char out[COMMAND_SIZE];
        put_command(out, link->sequence, KIND_END, c->s.time, 0.0, command_of(c));
        (void)send(link->socket, out, sizeof out, 0);
    }
    if (link->open) close(link->socket);
    link->open = false;
}

void model_init(Instance *c) {
    Link *link = MODEL(Link);
    model_free(c); /* initialised again: a new link */
    link->sequence = 0;
    link->socket = socket(AF_INET, SOCK_DGRAM, 0);
    if (link->socket < 0) {
        rt_fail(c, "cannot open a UDP socket (%s)", strerror(errno));
        return;
    }
    link->open = true;
    struct sockaddr_in rig;
    memset(&rig, 0, sizeof rig);
    rig.sin_family = AF_INET;
    rig.sin_port = htons((uint16_t)INT(port));
    rig.sin_addr.s_addr = htonl((uint32_t)INT(address_1) << 24 | (uint32_t)INT(address_2) << 16 |
                                (uint32_t)INT(address_3) << 8 | (uint32_t)INT(address_4));
    if (connect(link->socket, (struct sockaddr *)&rig, sizeof rig) != 0)
        rt_fail(c, "cannot address the rig at %d.%d.%d.%d:%d (%s)", INT(address_1), INT(address_2), INT(address_3),
                INT(address_4), INT(port), strerror(errno));
}

void model_outputs(Instance *c) {
    R(x_m) = R(measured_1);
    R(F_m) = R(measured_2);
    R(x) = R(measured_3);
    R(f_a) = R(measured_4);
}

void model_derivatives(Instance *c) { (void)c; }

void model_event(Instance *c, bool end_of_step) {
    Link *link = MODEL(Link);
    if (!end_of_step || !link->open) return;
    unsigned char out[COMMAND_SIZE], in[REPLY_SIZE + 1];
    double start = c->s.step_start, h = c->s.time - c->s.step_start;
    /* the value set at the step's start, held over the step */
    put_command(out, link->sequence, (uint32_t)INT(command_input), start, h, command_of(c));
    if (send(link->socket, out, sizeof out, 0) != (ssize_t)sizeof out) {
        rt_fail(c, "cannot send the command of step %u to the rig (%s)", link->sequence, strerror(errno));
        return;
    }
    struct pollfd wait = {link->socket, POLLIN, 0};
    int ready = poll(&wait, 1, (int)ceil(R(timeout) * 1000.0));
    ssize_t n = ready > 0 ? recv(link->socket, in, sizeof in, 0) : -1;
    if (ready == 0) {
        rt_fail(c, "no reply from the rig within %g s for step %u (t = %.6f s): is the rig controller running on "
                   "port %d?", R(timeout), link->sequence, start, INT(port));
        return;
    }
    if (n < 0) {
        rt_fail(c, "the rig at port %d did not take the command of step %u (t = %.6f s): %s", INT(port), link->sequence,
                start, errno == ECONNREFUSED ? "nothing listens there (is the rig controller running?)" : strerror(errno));
        return;
    }
    if (n != REPLY_SIZE || get_u32(in) != MAGIC) {
        rt_fail(c, "malformed reply from the rig for step %u (%ld bytes)", link->sequence, (long)n);
        return;
    }
    uint32_t sequence = get_u32(in + 4);
    if (sequence != link->sequence) {
        rt_fail(c, "the rig replied for step %u while step %u was expected: a packet was lost or duplicated",
                sequence, link->sequence);
        return;
    }
    for (int i = 0; i < 4; i++) (&R(measured_1))[i] = get_f64(in + 8 + 8 * i);
    link->sequence++;
    INT(steps)++;
}

bool model_output_derivative(Instance *c, int vr, int order, double *value) {
    (void)c, (void)vr, (void)order, (void)value;
    return false;
}
