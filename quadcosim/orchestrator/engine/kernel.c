/* The compiled stepping loop of the fixed-step masters (quadcosim/orchestrator/engine/kernel.py builds and binds it).

   It executes the plan FixedStep precomputes (quadcosim/orchestrator/engine/algorithm.py) for many macro steps
   without returning to Python: per phase n mod period a list of operations, each one FMI call
   (fmi2Set*, fmi2Get*, fmi2DoStep) or one value moved between the master's buffers, then the
   recorder's row. The same calls, with the same arguments, in the same order as the Python path,
   so both give the same results bit for bit. It returns to Python after the first step that
   reaches `stop_at` or `event_at`, at `end`, when the recorder's block is full, after `max_ns` of
   wall time, when `*sigint` is set, and at the first status worse than fmi2Warning (the failed
   operation and its status are given; the caller raises what the Python path raises).
   Strings read by fmi2GetString are copied at once into buffers of the kernel's (`qc_texts`), as
   the Python path copies them, since FMI 2.0 keeps them valid only until the FMU's next call.
   The derivative coupling adds fmi2SetRealInputDerivatives and fmi2GetRealOutputDerivatives
   (OP_RATES, OP_DERIVATIVES, order 1) and the secant of a ramp (OP_SECANT); a tangent is a copy or
   a conversion of a derivative. A new kind of call per node is a new operation kind here and in
   kernel.py. Built with -ffp-contract=off: `factor * x + offset` is rounded twice, as in Python. */

#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef int (*set_fn)(void *, const unsigned int *, size_t, const void *);
typedef int (*get_fn)(void *, const unsigned int *, size_t, void *);
typedef int (*step_fn)(void *, double, double, int);
typedef int (*order_fn)(void *, const unsigned int *, size_t, const int *, void *);

enum {
    OP_COPY_REAL, OP_COPY_INT, OP_CONVERT, OP_SET, OP_GET, OP_STEP, OP_COPY_TEXT, OP_GET_TEXT,
    OP_RATES, OP_DERIVATIVES, OP_SECANT
};

/* The copies of one String output batch: text[i] holds size[i] bytes (malloc'd, grown as needed). */
typedef struct {
    char **text;
    size_t *size;
    int64_t n;
} qc_texts;

typedef struct {
    int32_t kind;
    int32_t slave;    /* index into time_ns and slave_time */
    int64_t multiple; /* OP_STEP, OP_SECANT: the instance's step multiple */
    void *fn;         /* the FMU's C function (OP_SET, OP_GET, OP_STEP, OP_RATES, OP_DERIVATIVES) */
    void *component;
    void *vr;        /* value references (OP_SET, OP_GET, OP_RATES, OP_DERIVATIVES) */
    size_t count;    /* values in the call */
    void *values;    /* the call's values; the target buffer of a copy */
    void *source;    /* a copy's source buffer */
    int64_t target_index, source_index;
    double factor, offset; /* OP_CONVERT: target = factor * source + offset */
    qc_texts *texts;       /* OP_GET_TEXT: where the Strings are copied to */
    const int *orders;     /* OP_RATES, OP_DERIVATIVES: the order of each value (1) */
    const void *base;      /* OP_SECANT: target = (factor * source + offset - base[base_index]) / span */
    int64_t base_index;
} qc_op;

typedef struct {
    const void *source; /* an output buffer's first recorded value */
    int64_t offset;     /* its place in the row [bytes] */
    int64_t size;       /* [bytes] */
} qc_part;

typedef struct {
    /* the plan */
    const qc_op *ops;
    const int64_t *phases; /* phase p runs ops[phases[p]] .. ops[phases[p + 1] - 1] */
    int64_t period;
    double start, step;
    int64_t n_steps; /* steps of the whole run; -1: no stop time */
    /* the recorder: rows of row_size bytes, the time first, then the parts */
    char *block;
    int64_t row_size, rows, row; /* rows: capacity; row: the slot to write */
    const qc_part *parts;
    int64_t n_parts;
    int32_t record;      /* write a row at each point that is no event point */
    int32_t commit_each; /* every row is kept (else only the slot is written: an output grid) */
    /* limits of one call */
    double stop_at, event_at, end;
    int64_t max_ns;
    const volatile int *sigint;
    /* in and out */
    int64_t n;   /* macro steps done */
    double time; /* the last communication point reached [s] */
    int64_t *time_ns; /* per slave: time inside its calls, added to */
    double *slave_time; /* per slave: its communication point [s] */
    /* out */
    int64_t done;       /* steps made by this call */
    int32_t written;    /* the slot holds the last point's row, not yet kept */
    int64_t failed_op;  /* -1, or the operation that failed */
    int32_t status;     /* its status */
} qc_run;

static int64_t now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static void write_row(qc_run *r, double t) {
    char *row = r->block + r->row * r->row_size;
    const char *time = (const char *)&t;
    for (int k = 0; k < 8; k++) row[k] = time[k];
    for (int64_t p = 0; p < r->n_parts; p++) {
        const char *from = (const char *)r->parts[p].source;
        char *to = row + r->parts[p].offset;
        for (int64_t b = 0; b < r->parts[p].size; b++) to[b] = from[b];
    }
}

/* The Strings fmi2GetString left in values[0..n-1] copied into `texts`; values then point there.
   0, or 3 (fmi2Error) when there is no memory for a copy. */
static int copy_texts(qc_texts *texts, const char **values, size_t n) {
    for (size_t i = 0; i < n; i++) {
        if (values[i] == NULL) continue;
        const size_t size = strlen(values[i]) + 1;
        if (size > texts->size[i]) {
            char *grown = realloc(texts->text[i], size);
            if (grown == NULL) return 3;
            texts->text[i] = grown;
            texts->size[i] = size;
        }
        memcpy(texts->text[i], values[i], size);
        values[i] = texts->text[i];
    }
    return 0;
}

/* Free the copies (when the batch they belong to is gone). */
void qc_texts_free(qc_texts *texts) {
    for (int64_t i = 0; i < texts->n; i++) {
        free(texts->text[i]);
        texts->text[i] = NULL;
        texts->size[i] = 0;
    }
}

/* The span [s] of an instance's step of `op->multiple` macro steps of h, cut to the `left` ones. */
static double span_of(const qc_op *op, double h, int64_t left) {
    return op->multiple <= left ? h * (double)op->multiple : h * (double)left;
}

/* One macro step from t, the phase's operations in order; 0, or the failed status. The clock is
   read once before the step and once after each FMI call: each call's time is from the reading
   before it to the one after it (the copies between two calls, a few ns, go to the second), and
   *clock is the last reading. */
static int32_t macro_step(qc_run *r, double t, int64_t *clock) {
    const int64_t n = r->n;
    const int64_t left = r->n_steps < 0 ? INT64_MAX : r->n_steps - n;
    const double h = r->step;
    int64_t last = now_ns();
    for (int64_t k = r->phases[n % r->period]; k < r->phases[n % r->period + 1]; k++) {
        const qc_op *op = &r->ops[k];
        int status = 0;
        switch (op->kind) {
        case OP_COPY_REAL:
            ((double *)op->values)[op->target_index] = ((const double *)op->source)[op->source_index];
            continue;
        case OP_COPY_INT:
            ((int *)op->values)[op->target_index] = ((const int *)op->source)[op->source_index];
            continue;
        case OP_CONVERT:
            ((double *)op->values)[op->target_index] =
                op->factor * ((const double *)op->source)[op->source_index] + op->offset;
            continue;
        case OP_SECANT: {
            const double span = span_of(op, h, left);
            ((double *)op->values)[op->target_index] =
                (op->factor * ((const double *)op->source)[op->source_index] + op->offset -
                 ((const double *)op->base)[op->base_index]) / span;
            continue;
        }
        case OP_COPY_TEXT:
            ((const char **)op->values)[op->target_index] = ((const char **)op->source)[op->source_index];
            continue;
        case OP_GET_TEXT:
            status = ((get_fn)op->fn)(op->component, op->vr, op->count, op->values);
            if (status <= 1 && copy_texts(op->texts, (const char **)op->values, op->count)) status = 3;
            break;
        case OP_SET:
            status = ((set_fn)op->fn)(op->component, op->vr, op->count, op->values);
            break;
        case OP_GET:
            status = ((get_fn)op->fn)(op->component, op->vr, op->count, op->values);
            break;
        case OP_RATES:
        case OP_DERIVATIVES:
            status = ((order_fn)op->fn)(op->component, op->vr, op->count, op->orders, op->values);
            break;
        case OP_STEP: {
            const double size = span_of(op, h, left);
            r->slave_time[op->slave] = t;
            status = ((step_fn)op->fn)(op->component, t, size, 1);
            if (status <= 1) r->slave_time[op->slave] = t + size;
            break;
        }
        default:
            status = 3;
        }
        const int64_t now = now_ns();
        r->time_ns[op->slave] += now - last;
        last = now;
        if (status > 1) {
            r->failed_op = k;
            *clock = last;
            return status;
        }
    }
    *clock = last;
    return 0;
}

/* Step until one of the limits; see the top of this file. */
int qc_advance(qc_run *r) {
    const int64_t began = now_ns();
    int64_t clock = began;
    double t = r->time;
    r->done = 0;
    r->written = 0;
    r->failed_op = -1;
    r->status = 0;
    while (t < r->end) {
        if (*r->sigint) break;
        int32_t status = macro_step(r, t, &clock);
        if (status) {
            r->status = status;
            break;
        }
        r->n += 1;
        r->done += 1;
        t = r->start + (double)r->n * r->step;
        r->time = t;
        if (t >= r->event_at) { /* Python applies the events, then observes */
            if (r->written && r->commit_each) r->row += 1;
            r->written = 0;
            break;
        }
        if (r->record) {
            if (r->written && r->commit_each) r->row += 1;
            write_row(r, t);
            r->written = 1;
        }
        if (t >= r->stop_at || (r->commit_each && r->row == r->rows - 1)) break;
        if (clock - began > r->max_ns) break;
    }
    return r->status;
}
