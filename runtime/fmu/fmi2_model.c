/* FMI 2.0 Model Exchange interface of a vehicle-eom variant.
 *
 * The equations are the CasADi-generated functions of functions.c (see functions.h):
 * PREFIX_ode (t, x, u, p) -> (xdot, y), its forward derivative PREFIX_ode_fwd, and the
 * trim PREFIX_trim_start / _trim_step / _trim_x. model_data.h, written with them, holds
 * the sizes, value references, names, defaults, allowed ranges and start values.
 *
 * Value references (one numbering for all types):
 *   VR_X + i     state x_i            VR_DX + i   its derivative
 *   VR_U + i     real input i         VR_Y + k    output k (y[OUT_Y[k]])
 *   VR_P + j     parameter j          VR_V0       initial_speed
 *   VR_GEAR      gear (Integer)       VR_TRIM     trim (Boolean)
 *
 * With trim = true (the default) the states are computed when initialisation ends:
 * Newton's method on the trim conditions at the current parameters, inputs and
 * initial_speed, as vehicle-eom's own runs start. With trim = false they start from
 * the values set (or the start values of modelDescription.xml).
 *
 * The FMI 2.0 types are declared here, so the sources build on their own:
 *   gcc -shared -fPIC -O2 -ffp-contract=off sources/*.c -lm -o MODEL_IDENTIFIER.so
 */
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "functions.h"
#include "model_data.h"

#if defined(_WIN32)
#define FMI2_EXPORT __declspec(dllexport)
#else
#define FMI2_EXPORT __attribute__((visibility("default")))
#endif

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
#define fmi2True 1
#define fmi2False 0

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);

typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef struct {
    fmi2Boolean newDiscreteStatesNeeded;
    fmi2Boolean terminateSimulation;
    fmi2Boolean nominalsOfContinuousStatesChanged;
    fmi2Boolean valuesOfContinuousStatesChanged;
    fmi2Boolean nextEventTimeDefined;
    fmi2Real nextEventTime;
} fmi2EventInfo;

enum Phase { INSTANTIATED, INITIALISATION, EVENT, CONTINUOUS, TERMINATED };

/* the work vectors of one CasADi function */
typedef struct {
    const casadi_real **arg;
    casadi_real **res;
    casadi_int *iw;
    casadi_real *w;
} Work;

typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocate;
    fmi2CallbackFreeMemory release;
    fmi2ComponentEnvironment env;
    char name[256];
    int log;
    enum Phase phase;
    double time;
    double x[NX], u[NU], p[NP], v0;
    int trim;
    double xdot[NX], y[NY];
    int fresh; /* xdot and y belong to the current (t, x, u, p) */
    Work ode, fwd, start, step, xw;
} Model;

static void say(Model *m, fmi2Status status, const char *category, const char *fmt, ...) {
    char text[1024];
    va_list ap;
    if (!m->logger || (status == fmi2OK && !m->log)) return;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    m->logger(m->env, m->name, status, category, "%s", text);
}

static void *take(Model *m, casadi_int n, size_t size) {
    return m->allocate((size_t)(n > 0 ? n : 1), size);
}

typedef int (*work_sizes)(casadi_int *, casadi_int *, casadi_int *, casadi_int *);

static int make_work(Model *m, Work *k, work_sizes sizes) {
    casadi_int n_arg, n_res, n_iw, n_w;
    if (sizes(&n_arg, &n_res, &n_iw, &n_w)) return 1;
    k->arg = take(m, n_arg, sizeof(casadi_real *));
    k->res = take(m, n_res, sizeof(casadi_real *));
    k->iw = take(m, n_iw, sizeof(casadi_int));
    k->w = take(m, n_w, sizeof(casadi_real));
    return !(k->arg && k->res && k->iw && k->w);
}

static void free_work(Model *m, Work *k) {
    m->release((void *)k->arg);
    m->release(k->res);
    m->release(k->iw);
    m->release(k->w);
}

/* xdot and y at the current point; 0 on success */
static int evaluate(Model *m) {
    int i;
    if (m->fresh) return 0;
    m->ode.arg[0] = &m->time;
    m->ode.arg[1] = m->x;
    m->ode.arg[2] = m->u;
    m->ode.arg[3] = m->p;
    m->ode.res[0] = m->xdot;
    m->ode.res[1] = m->y;
    if (CAT(PREFIX, _ode)(m->ode.arg, m->ode.res, m->ode.iw, m->ode.w, 0)) {
        say(m, fmi2Error, "logStatusError", "the model equations failed at t = %g", m->time);
        return 1;
    }
    for (i = 0; i < NX; i++) {
        if (!isfinite(m->xdot[i])) {
            say(m, fmi2Error, "logStatusError", "the derivative of %s is not finite at t = %g (%s = %g)", X_NAME[i],
                m->time, X_NAME[i], m->x[i]);
            return 1;
        }
    }
    m->fresh = 1;
    return 0;
}

static int set_gear(Model *m, int gear) {
    if (gear < 1 || gear > N_GEARS) {
        say(m, fmi2Error, "logStatusError", "gear = %d is not a gear of the gearbox; use 1 to %d", gear, N_GEARS);
        return 1;
    }
    m->u[GEAR_U] = (double)gear;
    m->fresh = 0;
    return 0;
}

static int set_parameter(Model *m, int j, double value) {
    int below = P_STRICT_LOW[j] ? !(value > P_LOW[j]) : !(value >= P_LOW[j]);
    if (isnan(value) || below || value > P_HIGH[j]) {
        say(m, fmi2Error, "logStatusError", "parameter %s = %g is outside its allowed range %s%g, %g] %s", P_NAME[j],
            value, P_STRICT_LOW[j] ? "(" : "[", P_LOW[j], P_HIGH[j], P_UNIT[j]);
        return 1;
    }
    m->p[j] = value;
    m->fresh = 0;
    return 0;
}

/* the trimmed initial state (the README's "Initial state"); 0 on success */
static int trim_state(Model *m) {
    double prm[NP + NU + 3], w[NW], res[NW], dw[NW];
    int it, i;
    memcpy(prm, m->p, sizeof m->p);
    memcpy(prm + NP, m->u, sizeof m->u);
    prm[NP + NU] = m->v0;
    prm[NP + NU + 1] = m->p[GEAR_RATIO_P[(int)m->u[GEAR_U] - 1]] * m->p[I0_P];
    prm[NP + NU + 2] = m->time;
    m->start.arg[0] = prm;
    m->start.res[0] = w;
    if (CAT(PREFIX, _trim_start)(m->start.arg, m->start.res, m->start.iw, m->start.w, 0)) return 1;
    for (it = 0; it < TRIM_MAX_ITER; it++) {
        double rmax = 0, dmax = 0;
        m->step.arg[0] = w;
        m->step.arg[1] = prm;
        m->step.res[0] = res;
        m->step.res[1] = dw;
        if (CAT(PREFIX, _trim_step)(m->step.arg, m->step.res, m->step.iw, m->step.w, 0)) return 1;
        for (i = 0; i < NW; i++) {
            if (!isfinite(res[i]) || !isfinite(dw[i])) return 1;
            if (fabs(res[i]) > rmax) rmax = fabs(res[i]);
            if (fabs(dw[i]) > dmax) dmax = fabs(dw[i]);
        }
        if (rmax <= TRIM_ABSTOL) break;
        for (i = 0; i < NW; i++) w[i] -= dw[i];
        if (dmax <= TRIM_STEPTOL) break;
    }
    if (it == TRIM_MAX_ITER) return 1;
    m->xw.arg[0] = w;
    m->xw.arg[1] = prm;
    m->xw.res[0] = m->x;
    if (CAT(PREFIX, _trim_x)(m->xw.arg, m->xw.res, m->xw.iw, m->xw.w, 0)) return 1;
    m->fresh = 0;
    return 0;
}

FMI2_EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
FMI2_EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

FMI2_EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    (void)n;
    (void)categories;
    ((Model *)c)->log = on;
    return fmi2OK;
}

static void reset_values(Model *m) {
    memcpy(m->x, X_START, sizeof m->x);
    memcpy(m->u, U_START, sizeof m->u);
    memcpy(m->p, P_DEFAULT, sizeof m->p);
    m->v0 = V0_START;
    m->trim = 1;
    m->time = 0;
    m->fresh = 0;
    m->phase = INSTANTIATED;
}

FMI2_EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type type, fmi2String guid,
                                          fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn) {
    Model *m;
    (void)resourceLocation;
    (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    if (type != fmi2ModelExchange || !guid || strcmp(guid, MODEL_GUID) != 0) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              type != fmi2ModelExchange
                                  ? "this FMU is for Model Exchange only"
                                  : "the GUID does not match this FMU's modelDescription.xml (%s)",
                              MODEL_GUID);
        return NULL;
    }
    m = functions->allocateMemory(1, sizeof(Model));
    if (!m) return NULL;
    m->logger = functions->logger;
    m->allocate = functions->allocateMemory;
    m->release = functions->freeMemory;
    m->env = functions->componentEnvironment;
    snprintf(m->name, sizeof m->name, "%s", instanceName ? instanceName : MODEL_IDENTIFIER);
    m->log = loggingOn;
    if (make_work(m, &m->ode, CAT(PREFIX, _ode_work)) || make_work(m, &m->fwd, CAT(PREFIX, _ode_fwd_work)) ||
        make_work(m, &m->start, CAT(PREFIX, _trim_start_work)) ||
        make_work(m, &m->step, CAT(PREFIX, _trim_step_work)) || make_work(m, &m->xw, CAT(PREFIX, _trim_x_work))) {
        say(m, fmi2Fatal, "logStatusFatal", "out of memory");
        return NULL;
    }
    reset_values(m);
    return m;
}

FMI2_EXPORT void fmi2FreeInstance(fmi2Component c) {
    Model *m = c;
    if (!m) return;
    free_work(m, &m->ode);
    free_work(m, &m->fwd);
    free_work(m, &m->start);
    free_work(m, &m->step);
    free_work(m, &m->xw);
    m->release(m);
}

FMI2_EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    ((Model *)c)->time = startTime;
    ((Model *)c)->fresh = 0;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ((Model *)c)->phase = INITIALISATION;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Model *m = c;
    if (m->trim && trim_state(m)) {
        say(m, fmi2Error, "logStatusError",
            "the trimmed initial state could not be found at initial_speed = %g m/s in gear %d (Newton did not "
            "converge); check the parameters and the initial inputs, or set trim = false and the states",
            m->v0, (int)m->u[GEAR_U]);
        return fmi2Error;
    }
    m->phase = EVENT;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2Terminate(fmi2Component c) {
    ((Model *)c)->phase = TERMINATED;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    reset_values((Model *)c);
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Model *m = c;
    size_t i;
    for (i = 0; i < n; i++) {
        unsigned int r = vr[i];
        if (r < VR_X + NX) {
            value[i] = m->x[r - VR_X];
        } else if (r < VR_DX + NX) {
            if (evaluate(m)) return fmi2Error;
            value[i] = m->xdot[r - VR_DX];
        } else if (r < VR_U + NUR) {
            value[i] = m->u[U_REAL[r - VR_U]];
        } else if (r < VR_Y + NOUT) {
            if (evaluate(m)) return fmi2Error;
            value[i] = m->y[OUT_Y[r - VR_Y]];
        } else if (r < VR_P + NP) {
            value[i] = m->p[r - VR_P];
        } else if (r == VR_V0) {
            value[i] = m->v0;
        } else {
            say(m, fmi2Error, "logStatusError", "fmi2GetReal: %u is not the value reference of a Real", r);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Model *m = c;
    size_t i;
    for (i = 0; i < n; i++) {
        unsigned int r = vr[i];
        if (r < VR_X + NX) {
            m->x[r - VR_X] = value[i];
        } else if (r >= VR_U && r < VR_U + NUR) {
            m->u[U_REAL[r - VR_U]] = value[i];
        } else if (r >= VR_P && r < VR_P + NP) {
            if (set_parameter(m, (int)(r - VR_P), value[i])) return fmi2Error;
        } else if (r == VR_V0) {
            if (!(value[i] >= 0)) {
                say(m, fmi2Error, "logStatusError", "initial_speed = %g m/s: it must be >= 0", value[i]);
                return fmi2Error;
            }
            m->v0 = value[i];
        } else {
            say(m, fmi2Error, "logStatusError", "fmi2SetReal: %u is not the value reference of a settable Real", r);
            return fmi2Error;
        }
    }
    m->fresh = 0;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    Model *m = c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != VR_GEAR) {
            say(m, fmi2Error, "logStatusError", "fmi2GetInteger: %u is not the value reference of an Integer", vr[i]);
            return fmi2Error;
        }
        value[i] = (int)m->u[GEAR_U];
    }
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Integer value[]) {
    Model *m = c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != VR_GEAR) {
            say(m, fmi2Error, "logStatusError", "fmi2SetInteger: %u is not the value reference of an Integer", vr[i]);
            return fmi2Error;
        }
        if (set_gear(m, value[i])) return fmi2Error;
    }
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    Model *m = c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != VR_TRIM) {
            say(m, fmi2Error, "logStatusError", "fmi2GetBoolean: %u is not the value reference of a Boolean", vr[i]);
            return fmi2Error;
        }
        value[i] = m->trim;
    }
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Boolean value[]) {
    Model *m = c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != VR_TRIM) {
            say(m, fmi2Error, "logStatusError", "fmi2SetBoolean: %u is not the value reference of a Boolean", vr[i]);
            return fmi2Error;
        }
        m->trim = value[i] != fmi2False;
    }
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    (void)vr;
    (void)value;
    if (n) say(c, fmi2Error, "logStatusError", "this FMU has no String variables");
    return n ? fmi2Error : fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                     const fmi2String value[]) {
    (void)vr;
    (void)value;
    if (n) say(c, fmi2Error, "logStatusError", "this FMU has no String variables");
    return n ? fmi2Error : fmi2OK;
}

static fmi2Status no_state(fmi2Component c) {
    say(c, fmi2Error, "logStatusError", "this FMU does not save its state (canGetAndSetFMUstate is false)");
    return fmi2Error;
}

FMI2_EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return no_state(c);
}
FMI2_EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    return no_state(c);
}
FMI2_EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return no_state(c);
}
FMI2_EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)s;
    (void)size;
    return no_state(c);
}
FMI2_EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size) {
    (void)s;
    (void)b;
    (void)size;
    return no_state(c);
}
FMI2_EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s) {
    (void)s;
    (void)b;
    (void)size;
    return no_state(c);
}

/* exact directional derivatives from the CasADi forward derivative of the ODE:
   knowns are states, real inputs and parameters; unknowns derivatives and outputs */
FMI2_EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference unknown[], size_t n_unknown,
                                                    const fmi2ValueReference known[], size_t n_known,
                                                    const fmi2Real dv_known[], fmi2Real dv_unknown[]) {
    Model *m = c;
    double dt = 0, dx[NX], du[NU], dp[NP], dxdot[NX], dy[NY];
    size_t i;
    memset(dx, 0, sizeof dx);
    memset(du, 0, sizeof du);
    memset(dp, 0, sizeof dp);
    for (i = 0; i < n_known; i++) {
        unsigned int r = known[i];
        if (r < VR_X + NX) {
            dx[r - VR_X] += dv_known[i];
        } else if (r >= VR_U && r < VR_U + NUR) {
            du[U_REAL[r - VR_U]] += dv_known[i];
        } else if (r >= VR_P && r < VR_P + NP) {
            dp[r - VR_P] += dv_known[i];
        } else {
            say(m, fmi2Error, "logStatusError",
                "fmi2GetDirectionalDerivative: known %u is not a state, a real input or a parameter", r);
            return fmi2Error;
        }
    }
    m->fwd.arg[0] = &m->time;
    m->fwd.arg[1] = m->x;
    m->fwd.arg[2] = m->u;
    m->fwd.arg[3] = m->p;
    m->fwd.arg[4] = NULL;
    m->fwd.arg[5] = NULL;
    m->fwd.arg[6] = &dt;
    m->fwd.arg[7] = dx;
    m->fwd.arg[8] = du;
    m->fwd.arg[9] = dp;
    m->fwd.res[0] = dxdot;
    m->fwd.res[1] = dy;
    if (CAT(PREFIX, _ode_fwd)(m->fwd.arg, m->fwd.res, m->fwd.iw, m->fwd.w, 0)) return fmi2Error;
    for (i = 0; i < n_unknown; i++) {
        unsigned int r = unknown[i];
        if (r >= VR_DX && r < VR_DX + NX) {
            dv_unknown[i] = dxdot[r - VR_DX];
        } else if (r >= VR_Y && r < VR_Y + NOUT) {
            dv_unknown[i] = dy[OUT_Y[r - VR_Y]];
        } else if (r < VR_X + NX) { /* a state that is an output: its own seed */
            dv_unknown[i] = dx[r - VR_X];
        } else {
            say(m, fmi2Error, "logStatusError",
                "fmi2GetDirectionalDerivative: unknown %u is not a derivative or an output", r);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2EnterEventMode(fmi2Component c) {
    ((Model *)c)->phase = EVENT;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    (void)c;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    ((Model *)c)->phase = CONTINUOUS;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    Model *m = c;
    m->time = time;
    m->fresh = 0;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Model *m = c;
    if (nx != NX) {
        say(m, fmi2Error, "logStatusError", "fmi2SetContinuousStates: %zu states given, the FMU has %d", nx, NX);
        return fmi2Error;
    }
    memcpy(m->x, x, sizeof m->x);
    m->fresh = 0;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    Model *m = c;
    if (nx != NX) {
        say(m, fmi2Error, "logStatusError", "fmi2GetDerivatives: %zu derivatives asked for, the FMU has %d", nx, NX);
        return fmi2Error;
    }
    if (evaluate(m)) return fmi2Error;
    memcpy(derivatives, m->xdot, sizeof m->xdot);
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real indicators[], size_t ni) {
    (void)c;
    (void)indicators;
    return ni == 0 ? fmi2OK : fmi2Error;
}

FMI2_EXPORT fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Model *m = c;
    if (nx != NX) return fmi2Error;
    memcpy(x, m->x, sizeof m->x);
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real nominals[], size_t nx) {
    size_t i;
    (void)c;
    for (i = 0; i < nx; i++) nominals[i] = 1.0;
    return fmi2OK;
}
