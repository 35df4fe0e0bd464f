/*
 * Terminator3: y' = u from y(0) = y0 (u held over a step, so the step is exact), t_out = time,
 * and a simulation that ends at t_end. The step that reaches t_end ends as the parameter
 * `ending` says:
 *   1  terminateSimulation (fmi3OK): with early return allowed it stops at t_end and returns
 *      early there; without, y stops growing at t_end and the step goes on to its end (FMI 3.0:
 *      no early return unless allowed);
 *   2  fmi3Discard with terminateSimulation: it stops at t_end (lastSuccessfulTime = t_end);
 *   3  it returns early at t_end without ending the simulation, allowed or not (an FMU that
 *      breaks FMI 3.0's rule, for the master's tests);
 *   4  fmi3Discard without terminateSimulation: the step is not taken (it stays at its start).
 */
#include "model3.h"

void model_start(Values *v)
{
    v->float64[AT_Y] = v->float64[AT_Y0];
}

void model_outputs(Values *v)
{
    v->float64[AT_T_OUT] = v->time;
}

double model_step(Values *v, double h, fmi3Boolean early_return_allowed, Ending *ending)
{
    double t_end = v->float64[AT_T_END], end = v->time + h, stop = end;
    int mode = v->int32[AT_ENDING];
    if (end >= t_end) {
        stop = mode == 4 ? v->time : fmax(t_end, v->time);
        *ending = mode == 2 ? DISCARD : (mode == 3 ? RETURN_EARLY : (mode == 4 ? DISCARD_STEP : TERMINATE));
    }
    v->float64[AT_Y] += v->float64[AT_U] * (stop - v->time);
    return *ending == TERMINATE && !early_return_allowed ? end : stop;
}
