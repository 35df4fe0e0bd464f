/* The compiled stepping loop of the fixed-step masters (quadcosim/orchestrator/engine/kernel.py builds and binds it).

   It executes the plan FixedStep precomputes (quadcosim/orchestrator/engine/algorithm.py) for many macro steps
   without returning to Python: per phase n mod period a list of operations, each one FMI call
   (fmi2Set*, fmi2Get*, fmi2DoStep) or one value moved between the master's buffers, then the
   recorders' rows. The same calls, with the same arguments, in the same order as the Python path,
   so both give the same results bit for bit. It returns to Python after the first step that
   reaches `stop_at` or `event_at`, at `end`, when a recorder's block is full, after `max_ns` of
   wall time, when `*sigint` is set, and at the first status worse than fmi2Warning (the failed
   operation and its status are given; the caller raises what the Python path raises).
   Strings read by fmi2GetString are copied at once into buffers of the kernel's (`qc_texts`), as
   the Python path copies them, since FMI 2.0 keeps them valid only until the FMU's next call.
   The derivative coupling adds fmi2SetRealInputDerivatives and fmi2GetRealOutputDerivatives
   (OP_RATES, OP_DERIVATIVES, order 1) and the secant of a ramp (OP_SECANT); a tangent is a copy or
   a conversion of a derivative. The coupling indicator (defects.py) adds OP_GIVEN, what a node is
   given before it steps, and OP_DEFECTS, each connection's defect at the end of the macro step,
   on the records (`qc_link`) the Python path keeps too. A new kind of call per node is a new operation kind here and in
   kernel.py. Built with -ffp-contract=off: `factor * x + offset` is rounded twice, as in Python.
   `qc_layout` gives the size, offset and kind of every field of the structs kernel.py fills, which
   it checks against its ctypes mirrors before it uses the kernel.
   qc_tolerate, at the end, is the step controller of algorithm.Tolerance around the same
   operations: each try spans the step it chose (qc_run's `span`), and a rejected one is undone
   through the FMUs' states (OP_GET_STATE, OP_SET_STATE, OP_FREE_STATE) and a copy of the links. */

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <math.h>

typedef int (*set_fn)(void *, const unsigned int *, size_t, const void *);
typedef int (*get_fn)(void *, const unsigned int *, size_t, void *);
typedef int (*step_fn)(void *, double, double, int);
typedef int (*order_fn)(void *, const unsigned int *, size_t, const int *, void *);

enum {
    OP_COPY_REAL, OP_COPY_INT, OP_CONVERT, OP_SET, OP_GET, OP_STEP, OP_COPY_TEXT, OP_GET_TEXT,
    OP_RATES, OP_DERIVATIVES, OP_SECANT, OP_GIVEN, OP_DEFECTS, OP_GET_STATE, OP_SET_STATE, OP_FREE_STATE
};

typedef int (*state_fn)(void *, void *);

/* The structs kernel.py mirrors with ctypes, each a list of fields X(s, type, name), s the struct's
   name (for qc_layout, below): the struct is declared from its list and so is its layout, which
   kernel.py checks against its mirrors when it loads the kernel, so that no field is added, moved
   or retyped on one side alone. */
#define DECLARE(s, type, name) type name;

/* The copies of one String output batch: text[i] holds size[i] bytes (malloc'd, grown as needed). */
#define QC_TEXTS(X, s) \
    X(s, char **, text) \
    X(s, size_t *, size) \
    X(s, int64_t, n)
typedef struct { QC_TEXTS(DECLARE, _) } qc_texts;

#define QC_OP(X, s)                                                                                    \
    X(s, int32_t, kind)                                                                                \
    X(s, int32_t, slave)          /* index into time_ns and slave_time */                              \
    X(s, int64_t, multiple)       /* OP_STEP, OP_SECANT, OP_DEFECTS: the step multiple (1) */          \
    X(s, void *, fn)              /* the FMU's C function (OP_SET, OP_GET, OP_STEP, OP_RATES, ...) */  \
    X(s, void *, component)                                                                            \
    X(s, void *, vr)              /* value references (OP_SET, OP_GET, OP_RATES, OP_DERIVATIVES) */    \
    X(s, size_t, count)           /* values in the call */                                             \
    X(s, void *, values)          /* the call's values; the target buffer of a copy */                 \
    X(s, void *, source)          /* a copy's source buffer */                                         \
    X(s, int64_t, target_index)                                                                        \
    X(s, int64_t, source_index)                                                                        \
    X(s, double, factor)          /* OP_CONVERT: target = factor * source + offset */                  \
    X(s, double, offset)                                                                               \
    X(s, qc_texts *, texts)       /* OP_GET_TEXT: where the Strings are copied to */                   \
    X(s, const int *, orders)     /* OP_RATES, OP_DERIVATIVES: the order of each value (1) */          \
    X(s, const void *, base)      /* OP_SECANT: (factor * source + offset - base[base_index]) / span */ \
    X(s, int64_t, base_index)
typedef struct { QC_OP(DECLARE, _) } qc_op;

/* One connection the coupling indicator measures, and its record (defects.py, which has the
   Python path of the same arithmetic, and the definitions). */
#define QC_LINK(X, s)                                                                                  \
    X(s, const void *, source)    /* the producer's output buffer (fmi2Real) */                        \
    X(s, int64_t, source_index)                                                                        \
    X(s, double, factor)          /* y = factor * output + offset, in the consumer's unit */          \
    X(s, double, offset)                                                                               \
    X(s, const void *, input)     /* the consumer's input buffer */                                    \
    X(s, int64_t, input_index)                                                                         \
    X(s, const void *, rate)      /* a ramp's rate buffer; NULL: held */                               \
    X(s, int64_t, rate_index)                                                                          \
    X(s, const void *, derivative) /* a secant's producer output derivative buffer; NULL: none */      \
    X(s, int64_t, derivative_index)                                                                    \
    X(s, double, nominal)                                                                              \
    X(s, int64_t, noted)          /* 1: OP_GIVEN notes given and given_rate; 0: read at the end */    \
    X(s, double, given)                                                                                \
    X(s, double, given_rate)                                                                           \
    X(s, double, last)                                                                                 \
    X(s, double, scale)                                                                                \
    X(s, double, largest)                                                                              \
    X(s, double, at)                                                                                   \
    X(s, double, squares)                                                                              \
    X(s, int64_t, steps)                                                                               \
    X(s, int64_t, sign)                                                                                \
    X(s, int64_t, since)                                                                               \
    X(s, int64_t, run)                                                                                 \
    X(s, int64_t, longest)                                                                             \
    X(s, double, defect)          /* the last step's defect (the step controller's, qc_tolerate) */   \
    X(s, double, change)          /* its (y_k+1 - y_k) / s */
typedef struct { QC_LINK(DECLARE, _) } qc_link;

#define QC_PART(X, s)                                                                                  \
    X(s, const void *, source) /* an output buffer's first recorded value */                           \
    X(s, int64_t, offset)      /* its place in the row [bytes] */                                      \
    X(s, int64_t, size)        /* [bytes] */
typedef struct { QC_PART(DECLARE, _) } qc_part;

/* A recorder's block (kernel.py binds one per Recorder): rows of row_size bytes, the time first,
   then the parts. */
#define QC_TRACK(X, s)                                                                                 \
    X(s, char *, block)                                                                                \
    X(s, int64_t, row_size)                                                                            \
    X(s, int64_t, rows) /* capacity */                                                                 \
    X(s, int64_t, row)  /* the slot to write */                                                        \
    X(s, const qc_part *, parts)                                                                       \
    X(s, int64_t, n_parts)                                                                             \
    X(s, int32_t, commit_each) /* every row is kept (else only the slot is written: an output grid) */
typedef struct { QC_TRACK(DECLARE, _) } qc_track;

#define QC_RUN(X, s)                                                                                   \
    /* the plan */                                                                                     \
    X(s, const qc_op *, ops)                                                                           \
    X(s, const int64_t *, phases) /* phase p runs ops[phases[p]] .. ops[phases[p + 1] - 1] */          \
    X(s, int64_t, period)                                                                              \
    X(s, double, start)                                                                                \
    X(s, double, step)                                                                                 \
    X(s, int64_t, n_steps) /* steps of the whole run; -1: no stop time */                              \
    X(s, double, span)     /* > 0: every step's span (qc_tolerate's); 0: the grid's (span_of) */       \
    /* the recorders: each writes a row at each point that is no event point */                       \
    X(s, qc_track *, tracks)                                                                           \
    X(s, int64_t, n_tracks)                                                                            \
    /* limits of one call */                                                                           \
    X(s, double, stop_at)                                                                              \
    X(s, double, event_at)                                                                             \
    X(s, double, end)                                                                                  \
    X(s, int64_t, max_ns)                                                                              \
    X(s, const volatile int *, sigint)                                                                 \
    /* in and out */                                                                                   \
    X(s, int64_t, n)              /* macro steps done */                                               \
    X(s, double, time)            /* the last communication point reached [s] */                       \
    X(s, int64_t *, time_ns)      /* per slave: time of its runs of operations, added to */            \
    X(s, double *, slave_time)    /* per slave: its communication point [s] */                         \
    /* out */                                                                                          \
    X(s, int64_t, done)           /* steps made by this call */                                        \
    X(s, int32_t, written)        /* the tracks' slots hold the last point's row, not yet kept */      \
    X(s, int64_t, failed_op)      /* -1, or the operation that failed */                               \
    X(s, int32_t, status)         /* its status */
typedef struct { QC_RUN(DECLARE, _) } qc_run;

/* A buffer of the master's the snapshot keeps a copy of (Snapshot.live and Snapshot.saved). */
#define QC_COPY(X, s)                                                                                  \
    X(s, void *, live)                                                                                 \
    X(s, void *, saved)                                                                                \
    X(s, int64_t, size) /* [bytes] */
typedef struct { QC_COPY(DECLARE, _) } qc_copy;

/* The step controller of algorithm.Tolerance (qc_tolerate): its constants, the links it reads, its
   snapshot and its state, which kernel.py copies from the Tolerance before a call and back after. */
#define QC_CONTROL(X, s)                                                                               \
    /* the constants: algorithm.py's SAFETY, GROW, SHRINK, PI, ZIGZAG_FLOOR, ZIGZAG, BACK_OFF, RELAX,  \
       UNDER, FORGET */                                                                                \
    X(s, double, tolerance)                                                                            \
    X(s, double, safety)                                                                               \
    X(s, double, grow)                                                                                 \
    X(s, double, shrink)                                                                               \
    X(s, double, pi_now)                                                                               \
    X(s, double, pi_before)                                                                            \
    X(s, double, zigzag_floor)                                                                         \
    X(s, int64_t, zigzag_limit)                                                                        \
    X(s, double, back_off)                                                                             \
    X(s, double, relax)                                                                                \
    X(s, double, under)                                                                                \
    X(s, double, forget)                                                                               \
    X(s, double, min_step)                                                                             \
    X(s, double, max_step)                                                                             \
    /* the indicator's links, room for their copy (a rejected step leaves no trace), their orders */  \
    X(s, qc_link *, links)                                                                             \
    X(s, qc_link *, kept)                                                                              \
    X(s, int64_t, n_links)                                                                             \
    X(s, const double *, orders)  /* 1 (held, or lagging) or 2 (a ramp) */                             \
    X(s, const double *, lagged)  /* 1: its producer's outputs lag a step (Jacobi lagging) */         \
    /* the snapshot: slave k's OP_FREE_STATE, OP_GET_STATE, OP_SET_STATE are ops[states + 3 k ..] */  \
    X(s, int64_t, rollback)                                                                            \
    X(s, int64_t, states)                                                                              \
    X(s, int64_t, n_slaves)                                                                            \
    X(s, const qc_copy *, copies)                                                                      \
    X(s, int64_t, n_copies)                                                                            \
    /* in and out: the controller's state */                                                           \
    X(s, double, limit)           /* the latest time to reach (Tolerance.do_step's) [s] */            \
    X(s, double, h)                                                                                    \
    X(s, double, ceiling)                                                                              \
    X(s, double, unstable)                                                                             \
    X(s, double, previous)                                                                             \
    X(s, double, excess)                                                                               \
    X(s, double *, signs)         /* per link */                                                       \
    X(s, int64_t *, zigzag)       /* per link */                                                       \
    X(s, int64_t, rejected)                                                                            \
    X(s, int64_t, over)                                                                                \
    /* out: the steps tried since kernel.py took them, (t, H, accepted) each (realloc'd) */           \
    X(s, double *, history)                                                                            \
    X(s, int64_t, history_n)                                                                           \
    X(s, int64_t, history_size)
typedef struct { QC_CONTROL(DECLARE, _) } qc_control;

/* The text qc_layout writes: out holds capacity bytes, used counts what was asked to be written. */
typedef struct {
    char *out;
    size_t capacity, used;
} layout_text;

/* printf's text appended, cut where capacity ends (and NUL-terminated there). */
static void put(layout_text *w, const char *format, ...) {
    const size_t room = w->used < w->capacity ? w->capacity - w->used : 0;
    va_list args;
    va_start(args, format);
    w->used += (size_t)vsnprintf(room ? w->out + w->used : NULL, room, format, args);
    va_end(args);
}

/* What a field holds: f a floating-point number, i a signed integer, u an unsigned one, p a pointer. */
#define KIND(e) _Generic((e), double: 'f', int32_t: 'i', int64_t: 'i', size_t: 'u', default: 'p')
#define FIELD(s, type, name) \
    put(&w, #s "." #name " %zu %zu %c\n", offsetof(s, name), sizeof(((s *)0)->name), KIND(((s *)0)->name));
#define STRUCT(s, FIELDS) \
    put(&w, #s " %zu\n", sizeof(s)); \
    FIELDS(FIELD, s)

/* The layout of the structs above as text, for kernel.py to check its ctypes mirrors against: a
   line "struct size" per struct, then "struct.field offset size kind" per field (sizes and
   offsets in bytes, kind one of KIND's letters). Written into out (capacity bytes, cut and
   NUL-terminated when it is short); returns the length of the whole text. */
size_t qc_layout(char *out, size_t capacity) {
    layout_text w = {out, capacity, 0};
    STRUCT(qc_texts, QC_TEXTS)
    STRUCT(qc_op, QC_OP)
    STRUCT(qc_link, QC_LINK)
    STRUCT(qc_part, QC_PART)
    STRUCT(qc_track, QC_TRACK)
    STRUCT(qc_run, QC_RUN)
    STRUCT(qc_copy, QC_COPY)
    STRUCT(qc_control, QC_CONTROL)
    return w.used;
}

static int64_t now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* The row of the point t: its time, then the parts. memcpy, not a loop of bytes: -O2 leaves such a
   loop a byte at a time, ~65 ns a 252-byte row of the quadrotor, a sixth of the loop on the
   native FMUs. */
static void write_row(qc_track *tr, double t) {
    char *row = tr->block + tr->row * tr->row_size;
    memcpy(row, &t, sizeof t);
    for (int64_t p = 0; p < tr->n_parts; p++)
        memcpy(row + tr->parts[p].offset, tr->parts[p].source, (size_t)tr->parts[p].size);
}

/* The rows of the last point written are kept: each track that keeps every row moves to its next slot. */
static void keep_rows(qc_run *r) {
    if (!r->written) return;
    for (int64_t i = 0; i < r->n_tracks; i++)
        if (r->tracks[i].commit_each) r->tracks[i].row += 1;
}

/* Whether a track that keeps every row is at its block's last slot (Python then keeps the block). */
static int full(const qc_run *r) {
    for (int64_t i = 0; i < r->n_tracks; i++)
        if (r->tracks[i].commit_each && r->tracks[i].row == r->tracks[i].rows - 1) return 1;
    return 0;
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

/* The span [s] of an instance's step of `multiple` macro steps from point n: t_(n+multiple) - t_n,
   the points t_j = start + j h, n + multiple cut at the last step (FixedStep.span, its twin). */
static double span_of(const qc_run *r, int64_t n, int64_t multiple) {
    if (r->span > 0) return r->span;
    const int64_t end = r->n_steps < 0 || multiple <= r->n_steps - n ? n + multiple : r->n_steps;
    return (r->start + (double)end * r->step) - (r->start + (double)n * r->step);
}

/* What links[0..n-1]'s consumer is given over its step, right before it steps (OP_GIVEN). */
static void capture(qc_link *links, int64_t n) {
    for (int64_t c = 0; c < n; c++) {
        qc_link *l = &links[c];
        l->given = ((const double *)l->input)[l->input_index];
        l->given_rate = l->rate ? ((const double *)l->rate)[l->rate_index] : 0.0;
    }
}

/* The defects of the macro step from t over span, every output of its end read (OP_DEFECTS):
   Indicator.measure in defects.py, operation for operation; `amplitude` and `period` are its
   AMPLITUDE and PERIOD. */
static void measure(qc_link *links, int64_t n, double t, double span, double amplitude, int64_t period) {
    for (int64_t c = 0; c < n; c++) {
        qc_link *l = &links[c];
        if (!l->noted) capture(l, 1);
        const double y = l->factor * ((const double *)l->source)[l->source_index] + l->offset;
        const double a = fabs(y);
        if (a > l->scale) l->scale = a;
        const double last = l->last;
        double e = fabs(l->given - last);
        const double miss = fabs(l->given + l->given_rate * span - y);
        if (miss > e) e = miss;
        if (l->derivative) {
            const double bend =
                fabs(y - last - span * (l->factor * ((const double *)l->derivative)[l->derivative_index])) / 4.0;
            if (bend > e) e = bend;
        }
        if (e > l->largest) {
            l->largest = e;
            l->at = t + span;
        }
        l->squares += e * e;
        l->steps += 1;
        const double change = (y - last) / l->scale;
        l->defect = e;
        l->change = change;
        if (fabs(change) > amplitude) {
            const int64_t sign = change > 0 ? 1 : -1;
            if (sign == -l->sign) {
                l->run = l->since <= period ? l->run + 1 : 1;
                l->since = 0;
                if (l->run > l->longest) l->longest = l->run;
            }
            l->sign = sign;
        }
        l->since += 1;
        l->last = y;
    }
}

/* One macro step from t, the phase's operations in order; 0, or the failed status. The clock is
   read before the step, at each change of instance between two operations and after the last one:
   an instance's time is that of each run of its operations, its calls and the copies into its
   input buffers (a few ns). A Gauss-Seidel step of three instances reads it 5 times, not once per
   call (13): a reading costs about 25 ns, as much as a call of a native FMU. *clock is the last
   reading. */
static int32_t macro_step(qc_run *r, double t, int64_t *clock) {
    const int64_t n = r->n;
    int64_t last = now_ns();
    int32_t timed = -1; /* the instance the time since `last` goes to (none before the first op) */
    int status = 0;
    int64_t k = r->phases[n % r->period];
    for (const int64_t phase_end = r->phases[n % r->period + 1]; k < phase_end && status <= 1; k++) {
        const qc_op *op = &r->ops[k];
        if (op->slave != timed) {
            if (timed >= 0) {
                const int64_t now = now_ns();
                r->time_ns[timed] += now - last;
                last = now;
            }
            timed = op->slave;
        }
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
            const double span = span_of(r, n, op->multiple);
            ((double *)op->values)[op->target_index] =
                (op->factor * ((const double *)op->source)[op->source_index] + op->offset -
                 ((const double *)op->base)[op->base_index]) / span;
            continue;
        }
        case OP_GIVEN:
            capture((qc_link *)op->values + op->target_index, (int64_t)op->count);
            continue;
        case OP_DEFECTS:
            measure((qc_link *)op->values, (int64_t)op->count, t, span_of(r, n, op->multiple), op->factor,
                    op->base_index);
            continue;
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
            const double size = span_of(r, n, op->multiple);
            r->slave_time[op->slave] = t;
            status = ((step_fn)op->fn)(op->component, t, size, 1);
            if (status <= 1) r->slave_time[op->slave] = t + size;
            break;
        }
        default:
            status = 3;
        }
    }
    *clock = now_ns();
    if (timed >= 0) r->time_ns[timed] += *clock - last;
    if (status <= 1) return 0;
    r->failed_op = k - 1;
    return status;
}

/* --- The step controller: algorithm.Tolerance.do_step, operation for operation. --- */

/* The FMU-state operation ops[k] (OP_FREE_STATE, OP_GET_STATE, OP_SET_STATE) on the handle at its
   `values`, timed to its instance as Instance's calls are; a free of no state makes no call, and
   leaves none. 0, or the failed status (failed_op is then k). */
static int32_t state_op(qc_run *r, int64_t k) {
    const qc_op *op = &r->ops[k];
    void **handle = (void **)op->values;
    const int64_t began = now_ns();
    int status = 0;
    if (op->kind == OP_SET_STATE)
        status = ((state_fn)op->fn)(op->component, *handle);
    else if (op->kind == OP_GET_STATE || *handle != NULL)
        status = ((state_fn)op->fn)(op->component, handle);
    if (op->kind == OP_FREE_STATE) *handle = NULL;
    r->time_ns[op->slave] += now_ns() - began;
    if (status <= 1) return 0;
    r->failed_op = k;
    return status;
}

/* Snapshot.save: every saved state freed, every slave's state got, the buffers copied. */
static int32_t save(qc_run *r, qc_control *c) {
    int32_t status = 0;
    for (int64_t k = 0; k < c->n_slaves && !status; k++) status = state_op(r, c->states + 3 * k);
    for (int64_t k = 0; k < c->n_slaves && !status; k++) status = state_op(r, c->states + 3 * k + 1);
    for (int64_t i = 0; i < c->n_copies; i++) memmove(c->copies[i].saved, c->copies[i].live, (size_t)c->copies[i].size);
    return status;
}

/* Snapshot.restore(t): every slave back to its saved state at t, the buffers copied back. */
static int32_t restore(qc_run *r, qc_control *c, double t) {
    int32_t status = 0;
    for (int64_t k = 0; k < c->n_slaves && !status; k++) {
        status = state_op(r, c->states + 3 * k + 2);
        if (!status) r->slave_time[r->ops[c->states + 3 * k + 2].slave] = t;
    }
    for (int64_t i = 0; i < c->n_copies; i++) memmove(c->copies[i].live, c->copies[i].saved, (size_t)c->copies[i].size);
    return status;
}

/* A step tried, noted in the history; 3 (fmi2Error) when there is no memory for it. */
static int32_t note(qc_control *c, double t, double span, int accepted) {
    if (c->history_n == c->history_size) {
        const int64_t size = c->history_size ? 2 * c->history_size : 1024;
        double *grown = realloc(c->history, (size_t)size * 3 * sizeof(double));
        if (grown == NULL) return 3;
        c->history = grown;
        c->history_size = size;
    }
    double *row = c->history + 3 * c->history_n++;
    row[0] = t;
    row[1] = span;
    row[2] = accepted;
    return 0;
}

/* Free the history (kernel.py, when the controller is gone). */
void qc_control_free(qc_control *c) {
    free(c->history);
    c->history = NULL;
    c->history_n = c->history_size = 0;
}

/* Tolerance._try after the step of `span`: its largest defect in TOLs into *error, and the next
   step of the PI control (before the limits) into *proposed. */
static void judge(qc_control *c, double span, double *error, double *proposed) {
    if (!c->n_links) {
        *error = 0.0;
        *proposed = span * c->grow;
        return;
    }
    double largest = -INFINITY, excess = -INFINITY;
    for (int64_t i = 0; i < c->n_links; i++) {
        const double ratio = c->links[i].defect / c->links[i].scale / c->tolerance;
        const double lag = c->lagged[i] != 0.0 ? fabs(c->links[i].change) / c->tolerance : 0.0;
        if (!isfinite(ratio) || !isfinite(lag)) {
            *error = INFINITY;
            *proposed = span * c->shrink;
            return;
        }
        if (ratio > largest) largest = ratio;
        const double x = (ratio > lag ? ratio : lag) / c->safety;
        const double root = c->orders[i] == 2.0 ? sqrt(x) : x;
        if (root > excess) excess = root;
    }
    c->excess = excess > 1e-12 ? excess : 1e-12;
    double factor = pow(c->excess, -c->pi_now) * pow(c->previous, c->pi_before);
    if (factor < c->shrink) factor = c->shrink;
    if (factor > c->grow) factor = c->grow;
    *error = largest;
    *proposed = span * factor;
}

/* Tolerance._guard after a kept step of `span`. */
static void guard(qc_control *c, double span) {
    int64_t top = 0;
    for (int64_t i = 0; i < c->n_links; i++) {
        const double change = c->links[i].change;
        if (!(fabs(change) > c->zigzag_floor * c->tolerance)) continue;
        const double sign = change > 0 ? 1.0 : change < 0 ? -1.0 : 0.0;
        c->zigzag[i] = sign == -c->signs[i] ? c->zigzag[i] + 1 : 0;
        c->signs[i] = sign;
    }
    for (int64_t i = 0; i < c->n_links; i++)
        if (c->zigzag[i] > top) top = c->zigzag[i];
    if (c->n_links && top >= c->zigzag_limit) {
        c->unstable = span;
        c->ceiling = c->back_off * span > c->min_step ? c->back_off * span : c->min_step;
        for (int64_t i = 0; i < c->n_links; i++) c->zigzag[i] = 0;
    } else {
        c->unstable *= c->forget;
        double ceiling = c->max_step;
        if (c->ceiling * c->relax < ceiling) ceiling = c->ceiling * c->relax;
        if (c->under * c->unstable < ceiling) ceiling = c->under * c->unstable;
        c->ceiling = ceiling;
    }
    if (c->ceiling < c->h) c->h = c->ceiling;
}

/* Tolerance.do_step from t, the kept step's end into *reached; 0, or the failed status. */
static int32_t tolerance_step(qc_run *r, qc_control *c, double t, double *reached, int64_t *clock) {
    double before = INFINITY; /* the defect of the try before, in TOLs */
    for (;;) {
        const double H = c->h < c->limit - t ? c->h : c->limit - t;
        const int landing = c->limit - (t + H) < 1e-3 * H; /* no sliver before the limit */
        const double end = landing ? c->limit : t + H;
        int32_t status;
        if (c->rollback) {
            if ((status = save(r, c))) return status;
            memcpy(c->kept, c->links, (size_t)c->n_links * sizeof(qc_link));
        }
        r->span = end - t;
        status = macro_step(r, t, clock);
        r->span = 0.0;
        if (status) return status;
        double error, proposed;
        judge(c, end - t, &error, &proposed);
        c->h = proposed > c->min_step ? proposed : c->min_step;
        if (c->max_step < c->h) c->h = c->max_step;
        const int smallest = end - t <= c->min_step * (1 + 1e-9);
        const int stuck = error > 0.9 * before;
        if (error <= 1.0 || smallest || stuck || !c->rollback) {
            if (note(c, t, end - t, 1)) return 3;
            c->over += error > 1.0;
            c->previous = c->excess;
            guard(c, end - t);
            *reached = end;
            return 0;
        }
        if (note(c, t, end - t, 0)) return 3;
        before = error;
        if ((status = restore(r, c, t))) return status;
        memcpy(c->links, c->kept, (size_t)c->n_links * sizeof(qc_link));
        c->rejected += 1;
    }
}

/* One macro step of a loop (`run`): from t, its end into *reached; 0, or the failed status. */
typedef int32_t (*stepper)(qc_run *r, qc_control *c, double t, double *reached, int64_t *clock);

/* The fixed step's: the phase's operations, to the grid's next point start + n h. */
static int32_t fixed_step(qc_run *r, qc_control *c, double t, double *reached, int64_t *clock) {
    (void)c;
    const int32_t status = macro_step(r, t, clock);
    if (status) return status;
    r->n += 1;
    *reached = r->start + (double)r->n * r->step;
    return 0;
}

/* Steps from r->time while it is before r->end, returning after the first step that reaches
   `stop_at`, `event_at` or `limit`, at a full block, after `max_ns`, on Ctrl-C and at a failure. */
static int run(qc_run *r, qc_control *c, stepper step, double limit) {
    const int64_t began = now_ns();
    int64_t clock = began;
    double t = r->time;
    r->done = 0;
    r->written = 0;
    r->failed_op = -1;
    r->status = 0;
    while (t < r->end) {
        if (*r->sigint) break;
        double reached;
        int32_t status = step(r, c, t, &reached, &clock);
        if (status) {
            r->status = status;
            break;
        }
        r->done += 1;
        t = r->time = reached;
        if (t >= r->event_at) { /* Python applies the events, then observes */
            keep_rows(r);
            r->written = 0;
            break;
        }
        if (r->n_tracks) {
            keep_rows(r);
            for (int64_t i = 0; i < r->n_tracks; i++) write_row(&r->tracks[i], t);
            r->written = 1;
        }
        if (t >= r->stop_at || t >= limit || full(r)) break;
        if (clock - began > r->max_ns) break;
    }
    return r->status;
}

/* Fixed steps until one of the limits; see the top of this file. */
int qc_advance(qc_run *r) { return run(r, NULL, fixed_step, INFINITY); }

/* The tolerance's controller's steps, each to at most c->limit, where it returns too. */
int qc_tolerate(qc_run *r, qc_control *c) { return run(r, c, tolerance_step, c->limit); }
