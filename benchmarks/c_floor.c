/* (c) in C: the twelve FMI calls of a Gauss-Seidel step, made from C for `steps` steps (floor.py).

   calls[k] is one FMI call of the step, in the master's order; the doSteps (k = 0, 3, 7) take
   (t, h), the others (value references, count, values). No status check, no timer, no copy.
   floor_times makes the same loop from step `first` with each call timed: ns[(n - first) * n_calls + k].
   clock_ns: the cost of one reading of the clock our kernel reads (CLOCK_MONOTONIC), over n readings. */

#include <stddef.h>
#include <stdint.h>
#include <time.h>

typedef int (*set_fn)(void *, const unsigned int *, size_t, const void *);
typedef int (*step_fn)(void *, double, double, int);

typedef struct {
    void *fn, *component, *vr;
    size_t count;
    void *values;
} call;

static inline void make(const call *c, double t, double h) {
    if (c->vr == NULL)
        ((step_fn)c->fn)(c->component, t, h, 1);
    else
        ((set_fn)c->fn)(c->component, c->vr, c->count, c->values);
}

void floor_run(const call *calls, int n_calls, double h, long steps) {
    for (long n = 0; n < steps; n++) {
        const double t = n * h;
        for (int k = 0; k < n_calls; k++) make(&calls[k], t, h);
    }
}

static int64_t now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

void floor_times(const call *calls, int n_calls, double h, long first, long steps, int64_t *ns) {
    for (long n = first; n < first + steps; n++) {
        const double t = n * h;
        for (int k = 0; k < n_calls; k++) {
            const int64_t t0 = now_ns();
            make(&calls[k], t, h);
            ns[(n - first) * n_calls + k] = now_ns() - t0;
        }
    }
}

double clock_ns(long n) {
    int64_t sum = 0;
    const int64_t began = now_ns();
    for (long k = 0; k < n; k++) sum += now_ns();
    const int64_t spent = now_ns() - began;
    return sum == 0 ? 0.0 : (double)spent / (double)n; /* sum read: the readings are not optimised away */
}
