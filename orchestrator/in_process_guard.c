/* The last word of a run whose FMUs run in the rths process (rths run --in-process). An FMU that crashes
   the process (SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT) or calls exit() ends it where no Python code runs
   again; while armed, these handlers write one line on stderr first (what ended it, after how many
   communication points, what is left), then the crash goes on (the signal, re-raised with its default
   action) or the process exits with 1, "run failed" (never the FMU's own code, which may read as another
   rths exit code). Async-signal-safe: write(), sigaction(), raise(), _exit() only. */

#define _GNU_SOURCE
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char before[4096], after[4096];
static const long long *points_done; /* the run's outcome[0] */
static volatile sig_atomic_t armed;
static int exit_registered;
static const int FATAL[] = {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT};
static const char *const NAMES[] = {"SIGSEGV", "SIGBUS", "SIGFPE", "SIGILL", "SIGABRT"};
#define N_FATAL (sizeof FATAL / sizeof FATAL[0])
static struct sigaction previous[N_FATAL];

static void say(const char *text) {
    ssize_t written = write(2, text, strlen(text));
    (void)written;
}

static void say_number(long long n) {
    char digits[24];
    int i = sizeof digits - 1;
    digits[i] = 0;
    if (n < 0) n = 0;
    do { digits[--i] = (char)('0' + n % 10); n /= 10; } while (n && i > 0);
    say(digits + i);
}

static void last_word(const char *what, long long code) {
    say(before);
    say(what);
    if (code >= 0) { say_number(code); say(")"); }
    say(" after ");
    say_number(points_done ? *points_done : 0);
    say(after);
}

static void on_fatal_signal(int sig) {
    if (armed) {
        armed = 0;
        for (unsigned i = 0; i < N_FATAL; i++)
            if (FATAL[i] == sig) last_word(NAMES[i], -1);
    }
    signal(sig, SIG_DFL);
    raise(sig);
}

static void on_exit_call(int status, void *unused) {
    (void)unused;
    if (!armed) return;
    armed = 0;
    last_word("exit(", status);
    _exit(1);
}

/* before: the line up to what ended the process; after: from the count of points to the end of the line */
void rths_guard_arm(const char *text_before, const char *text_after, const long long *outcome) {
    strncpy(before, text_before, sizeof before - 1);
    strncpy(after, text_after, sizeof after - 1);
    points_done = outcome;
    if (!exit_registered) exit_registered = on_exit(on_exit_call, NULL) == 0;
    struct sigaction action;
    memset(&action, 0, sizeof action);
    action.sa_handler = on_fatal_signal;
    sigemptyset(&action.sa_mask);
    for (unsigned i = 0; i < N_FATAL; i++) sigaction(FATAL[i], &action, &previous[i]);
    armed = 1;
}

void rths_guard_disarm(void) {
    armed = 0;
    for (unsigned i = 0; i < N_FATAL; i++) sigaction(FATAL[i], &previous[i], NULL);
}
