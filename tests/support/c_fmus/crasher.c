/*
 * Crasher: y' = u from y(0) = y0 (u held over a step, so the step is exact), steps = steps done.
 * The step numbered crash_step (counted from 1; 0: none) crashes the process the FMU is in, as a
 * buggy FMU does: crash_kind 1 writes through a null pointer (SIGSEGV), 2 calls abort()
 * (SIGABRT), 3 raises SIGBUS (what a truncated binary does when its missing pages are read).
 */
#include <signal.h>
#include <stdlib.h>

#include "model.h"

void model_start(Values *v)
{
    v->real[VR_Y] = v->real[VR_Y0];
    v->integer[VR_STEPS] = 0;
}

void model_outputs(Values *v)
{
    (void)v;
}

static void crash(int kind)
{
    volatile int *nowhere = NULL;
    if (kind == 1) *nowhere = 1;
    if (kind == 2) abort();
    if (kind == 3) raise(SIGBUS);
}

double model_step(Values *v, double h)
{
    if (v->integer[VR_STEPS] + 1 == v->integer[VR_CRASH_STEP]) crash(v->integer[VR_CRASH_KIND]);
    v->real[VR_Y] += v->real[VR_U] * h;
    v->integer[VR_STEPS] += 1;
    return v->time + h;
}
