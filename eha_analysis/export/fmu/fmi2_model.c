/* fmi2_model.c: the FMI 2.0 Model Exchange implementation of the EHA plant (a template).
 *
 * This file is the fixed part of the FMU that eha_analysis.export.fmu builds: the FMI calls
 * around the plant's equations (instance, modes, value references, the valve's events). It
 * does not compile on its own: the equations and the layout come from the generated header
 * eha_model.h (eha_analysis.export.fmu.header), printed from the sympy equations of
 * eha_analysis.core.model.plant_equations for one parameter set and start point. The FMU
 * ships this file as sources/<modelIdentifier>.c beside that header. Built with
 * -std=c99 -Wall -Wextra, warning-free (tests/test_fmu.py compiles it with -Werror).
 *
 * From the header: MODEL_NAME, MODEL_GUID; the sizes NX (states), NU (inputs), NP
 * (parameters, the last valve_by_pressure), NM (frozen switches), NAUX (auxiliary
 * outputs); the value references VR_X, VR_DX, VR_U, VR_AUX, VR_P; the start values
 * X_START, U_START, P_START, the tunable flags P_TUNABLE, the nominals X_NOMINAL; and the
 * printed functions eha_rhs, eha_aux, eha_switch, eha_switch_rate, eha_indicators,
 * eha_conditions, eha_indicator_rates.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#include "eha_model.h"

#if !defined(EHA_MODEL_H) || !defined(MODEL_GUID) || !defined(NX) || !defined(VR_P)
#error "eha_model.h must define the model's layout (eha_analysis.export.fmu.header)"
#endif
#if VR_DX != VR_X + NX || VR_U != VR_DX + NX || VR_AUX != VR_U + NU || VR_P != VR_AUX + NAUX
#error "eha_model.h: the value references must follow one another (x, der(x), u, aux, p)"
#endif

#define NPR (NP - 1)   /* the Real parameters */
#define NZ (2 + NM)    /* event indicators: the valve's two, then one per mode */

enum { VALVE_HEAD = 0, VALVE_ROD = 1, VALVE_SLIDE = 2 };

enum { ST_INSTANTIATED, ST_INIT, ST_EVENT, ST_CONT, ST_TERMINATED };

typedef struct {            /* everything fmi2GetFMUstate saves */
    double time;
    double x[NX], u[NU], p[NP], m[NM];
    int valve;              /* VALVE_HEAD, VALVE_ROD or VALVE_SLIDE */
    int status;
    int valid;              /* dx, aux, a1, a0 below are up to date */
    double dx[NX], aux[NAUX], a1, a0;
} State;

typedef struct {
    State s;
    int logging;
    char *name;
    fmi2CallbackFunctions cb;
} Model;

static void logmsg(Model *M, fmi2Status st, fmi2String cat, const char *fmt, ...)
{
    char buf[512];
    va_list ap;
    if (!M->cb.logger || (!M->logging && st < fmi2Warning)) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    M->cb.logger(M->cb.componentEnvironment, M->name, st, cat, "%s", buf);
}

/* The rates of both valve positions and the rate of g in each (a1: rod side, a0: head). */
static void both_positions(const State *s, double *f1, double *f0, double *a1, double *a0)
{
    eha_rhs(s->x, s->u, s->p, 1.0, s->m, f1);
    eha_rhs(s->x, s->u, s->p, 0.0, s->m, f0);
    *a1 = eha_switch_rate(f1, s->p);
    *a0 = eha_switch_rate(f0, s->p);
}

/* Share of the rod-side position while sliding (kernels.sliding_rate). */
static double sliding_share(double a1, double a0)
{
    if (a0 <= 0.0) return 0.0;
    if (a1 >= 0.0) return 1.0;
    return a0 / (a0 - a1);
}

static void compute(State *s)
{
    int i;
    if (s->valid) return;
    if (s->valve == VALVE_SLIDE) {
        double f1[NX], f0[NX], b1[NAUX], b0[NAUX], lam;
        both_positions(s, f1, f0, &s->a1, &s->a0);
        lam = sliding_share(s->a1, s->a0);
        eha_aux(s->x, s->u, s->p, 1.0, s->m, b1);
        eha_aux(s->x, s->u, s->p, 0.0, s->m, b0);
        for (i = 0; i < NX; i++) s->dx[i] = lam * f1[i] + (1.0 - lam) * f0[i];
        for (i = 0; i < NAUX; i++) s->aux[i] = lam * b1[i] + (1.0 - lam) * b0[i];
    } else {
        double rod = s->valve == VALVE_ROD ? 1.0 : 0.0;
        eha_rhs(s->x, s->u, s->p, rod, s->m, s->dx);
        eha_aux(s->x, s->u, s->p, rod, s->m, s->aux);
        s->a1 = s->a0 = 0.0;
    }
    s->valid = 1;
}

/* The valve position where g has reached zero (or crossed it): as
 * kernels.valve_switch_substep decides at a located switch, by the rates of g in both
 * positions, not by the sign of a g that is zero to within rounding: sliding if both push g
 * back to zero (a0 > 0 > a1), the head side if both push it below zero, the rod side if
 * both push it above, and where both push it away, the side g is on (rod side at g = 0,
 * the project's g >= 0). */
static int valve_on_surface(double g, double a1, double a0)
{
    if (a0 > 0.0 && a1 < 0.0) return VALVE_SLIDE;
    if (a1 < 0.0) return VALVE_HEAD;
    if (a0 > 0.0) return VALVE_ROD;
    return g < 0.0 ? VALVE_HEAD : VALVE_ROD;
}

/* The valve position after an event: on its own side of g = 0 it stays; sliding ends
 * where a0 or a1 reaches zero (kernels.sliding_rate: the head side first). */
static int valve_decide(int valve, double g, double a1, double a0)
{
    if (valve == VALVE_SLIDE) {
        if (a0 > 0.0 && a1 < 0.0) return VALVE_SLIDE;
        return a0 <= 0.0 ? VALVE_HEAD : VALVE_ROD;
    }
    if (g != 0.0 && valve == (g > 0.0 ? VALVE_ROD : VALVE_HEAD)) return valve;
    return valve_on_surface(g, a1, a0);
}

/* Modes from the signs of their indicators at the current state and inputs (where one is
 * exactly zero, from the sign of its rate: the side the state is heading for; where that is
 * zero too, from the relation itself), then the valve. */
static void update_modes(Model *M, int initial)
{
    State *s = &M->s;
    double f1[NX], f0[NX], z[NM + 1], zr[NM + 1], cond[NM + 1], before[NM + 1], a1, a0, g;
    int old = s->valve, i;
    memcpy(before, s->m, sizeof s->m);
    compute(s);
    eha_indicators(s->x, s->u, s->p, z);
    eha_indicator_rates(s->x, s->u, s->p, s->dx, zr);
    eha_conditions(s->x, s->u, s->p, cond);
    for (i = 0; i < NM; i++) {
        double v = z[i] != 0.0 ? z[i] : zr[i];
        s->m[i] = v > 0.0 ? 1.0 : (v < 0.0 ? 0.0 : cond[i]);
    }
    s->valid = 0;
    both_positions(s, f1, f0, &a1, &a0);
    g = eha_switch(s->x, s->p);
    if (initial) {
        if (g > 0.0) s->valve = VALVE_ROD;
        else if (g < 0.0) s->valve = VALVE_HEAD;
        else s->valve = valve_on_surface(g, a1, a0);
    } else {
        s->valve = valve_decide(s->valve, g, a1, a0);
    }
    s->valid = 0;
    if (s->valve != old)
        logmsg(M, fmi2OK, "logEvents", "t = %.17g: valve %d -> %d (g = %.6g, a1 = %.6g, "
               "a0 = %.6g)", s->time, old, s->valve, g, a1, a0);
    for (i = 0; i < NM; i++)
        if (s->m[i] != before[i])
            logmsg(M, fmi2OK, "logEvents", "t = %.17g: mode_%d -> %g (indicator %.6g)", s->time,
                   i + 1, s->m[i], z[i]);
}

static void set_defaults(State *s)
{
    memset(s, 0, sizeof *s);
    memcpy(s->x, X_START, sizeof s->x);
    memcpy(s->u, U_START, sizeof s->u);
    memcpy(s->p, P_START, sizeof s->p);
    s->valve = VALVE_ROD;
    s->status = ST_INSTANTIATED;
}

/* The calculated values, with the modes taken from the state before initialization ends. */
static State *ready(Model *M)
{
    State *s = &M->s;
    if (s->status == ST_INSTANTIATED || s->status == ST_INIT) update_modes(M, 1);
    compute(s);
    return s;
}

#define MODEL(c) Model *M = (Model *)(c); if (!M) return fmi2Error

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    MODEL(c);
    (void)nCategories; (void)categories;
    M->logging = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    Model *M;
    (void)fmuResourceLocation; (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    if (fmuType != fmi2ModelExchange || !fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "%s", fmuType != fmi2ModelExchange
                              ? "this FMU provides Model Exchange only"
                              : "GUID does not match the modelDescription.xml");
        return NULL;
    }
    M = (Model *)functions->allocateMemory(1, sizeof(Model));
    if (!M) return NULL;
    M->cb = *functions;
    M->logging = loggingOn;
    if (!instanceName) instanceName = MODEL_NAME;
    M->name = (char *)functions->allocateMemory(strlen(instanceName) + 1, 1);
    if (M->name) strcpy(M->name, instanceName);
    set_defaults(&M->s);
    return M;
}

void fmi2FreeInstance(fmi2Component c)
{
    Model *M = (Model *)c;
    if (!M) return;
    if (M->name) M->cb.freeMemory(M->name);
    M->cb.freeMemory(M);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    MODEL(c);
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    M->s.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    MODEL(c);
    M->s.status = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    MODEL(c);
    update_modes(M, 1);
    M->s.status = ST_EVENT;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    MODEL(c);
    M->s.status = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    MODEL(c);
    set_defaults(&M->s);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    size_t i;
    State *s;
    MODEL(c);
    s = ready(M);
    for (i = 0; i < nvr; i++) {
        fmi2ValueReference r = vr[i];
        if (r < VR_DX) value[i] = s->x[r - VR_X];
        else if (r < VR_U) value[i] = s->dx[r - VR_DX];
        else if (r < VR_AUX) value[i] = s->u[r - VR_U];
        else if (r < VR_P) value[i] = s->aux[r - VR_AUX];
        else if (r < VR_P + NPR) value[i] = s->p[r - VR_P];
        else {
            logmsg(M, fmi2Error, "logStatusError", "fmi2GetReal: no Real with vr %u", r);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    size_t i;
    State *s;
    MODEL(c);
    s = ready(M);
    for (i = 0; i < nvr; i++) {
        if (vr[i] != 0) {
            logmsg(M, fmi2Error, "logStatusError", "fmi2GetInteger: no Integer with vr %u", vr[i]);
            return fmi2Error;
        }
        value[i] = s->valve;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    size_t i;
    State *s;
    MODEL(c);
    s = ready(M);
    for (i = 0; i < nvr; i++) {
        if (vr[i] == 0) value[i] = s->p[NP - 1] > 0.5;
        else if (vr[i] <= NM) value[i] = s->m[vr[i] - 1] > 0.5;
        else {
            logmsg(M, fmi2Error, "logStatusError", "fmi2GetBoolean: no Boolean with vr %u", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    MODEL(c);
    (void)vr; (void)value;
    if (nvr == 0) return fmi2OK;
    logmsg(M, fmi2Error, "logStatusError", "fmi2GetString: the FMU has no String variables");
    return fmi2Error;
}

static int before_init(const State *s)
{
    return s->status == ST_INSTANTIATED || s->status == ST_INIT;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    size_t i;
    State *s;
    MODEL(c);
    s = &M->s;
    for (i = 0; i < nvr; i++) {
        fmi2ValueReference r = vr[i];
        if (r < VR_DX && before_init(s)) s->x[r - VR_X] = value[i];
        else if (r >= VR_U && r < VR_AUX) s->u[r - VR_U] = value[i];
        else if (r >= VR_P && r < VR_P + NPR
                 && (before_init(s) || (s->status == ST_EVENT && P_TUNABLE[r - VR_P])))
            s->p[r - VR_P] = value[i];
        else {
            logmsg(M, fmi2Error, "logStatusError", "fmi2SetReal: vr %u cannot be set now", r);
            return fmi2Error;
        }
    }
    s->valid = 0;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    MODEL(c);
    (void)vr; (void)value;
    if (nvr == 0) return fmi2OK;
    logmsg(M, fmi2Error, "logStatusError", "fmi2SetInteger: the valve state is calculated");
    return fmi2Error;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    size_t i;
    MODEL(c);
    for (i = 0; i < nvr; i++) {
        if (vr[i] == 0 && before_init(&M->s)) M->s.p[NP - 1] = value[i] ? 1.0 : 0.0;
        else {
            logmsg(M, fmi2Error, "logStatusError", "fmi2SetBoolean: vr %u cannot be set now",
                   vr[i]);
            return fmi2Error;
        }
    }
    M->s.valid = 0;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    MODEL(c);
    (void)vr; (void)value;
    if (nvr == 0) return fmi2OK;
    logmsg(M, fmi2Error, "logStatusError", "fmi2SetString: the FMU has no String variables");
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    MODEL(c);
    if (!*FMUstate) *FMUstate = M->cb.allocateMemory(1, sizeof(State));
    if (!*FMUstate) return fmi2Error;
    memcpy(*FMUstate, &M->s, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    MODEL(c);
    if (!FMUstate) return fmi2Error;
    memcpy(&M->s, FMUstate, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    MODEL(c);
    if (FMUstate && *FMUstate) {
        M->cb.freeMemory(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    MODEL(c);
    (void)FMUstate;
    *size = sizeof(State);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte data[],
                                 size_t size)
{
    MODEL(c);
    if (!FMUstate || size < sizeof(State)) return fmi2Error;
    memcpy(data, FMUstate, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte data[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    MODEL(c);
    if (size != sizeof(State)) return fmi2Error;
    if (!*FMUstate) *FMUstate = M->cb.allocateMemory(1, sizeof(State));
    if (!*FMUstate) return fmi2Error;
    memcpy(*FMUstate, data, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    MODEL(c);
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown;
    (void)dvUnknown;
    logmsg(M, fmi2Error, "logStatusError", "directional derivatives are not provided");
    return fmi2Error;
}

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    MODEL(c);
    M->s.status = ST_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo)
{
    MODEL(c);
    update_modes(M, 0);
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    MODEL(c);
    M->s.status = ST_CONT;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation)
{
    MODEL(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    MODEL(c);
    M->s.time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    MODEL(c);
    if (nx != NX) return fmi2Error;
    memcpy(M->s.x, x, sizeof M->s.x);
    M->s.valid = 0;
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    State *s;
    MODEL(c);
    if (nx != NX) return fmi2Error;
    s = ready(M);
    memcpy(derivatives, s->dx, sizeof s->dx);
    return fmi2OK;
}

/* An indicator that is exactly zero is reported on the side of the mode the FMU is in, so
 * that the integrator sees the sign change when the state leaves zero for the other side
 * (CVode, for one, ignores a root function that starts at zero until it has left it). */
static double side_of(double z, int positive)
{
    if (z != 0.0) return z;
    return positive ? 1e-200 : -1e-200;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    State *s;
    int i;
    MODEL(c);
    if (ni != NZ) return fmi2Error;
    s = ready(M);
    if (s->valve == VALVE_SLIDE) {  /* sliding ends where a0 or a1 reaches zero */
        eventIndicators[0] = side_of(s->a0, 1);
        eventIndicators[1] = side_of(-s->a1, 1);
    } else {
        eventIndicators[0] = side_of(eha_switch(s->x, s->p), s->valve == VALVE_ROD);
        eventIndicators[1] = 1.0;
    }
    eha_indicators(s->x, s->u, s->p, eventIndicators + 2);
    for (i = 0; i < NM; i++)
        eventIndicators[2 + i] = side_of(eventIndicators[2 + i], s->m[i] > 0.5);
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    MODEL(c);
    if (nx != NX) return fmi2Error;
    memcpy(x, M->s.x, sizeof M->s.x);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    MODEL(c);
    if (nx != NX) return fmi2Error;
    memcpy(x_nominal, X_NOMINAL, sizeof X_NOMINAL);
    return fmi2OK;
}
