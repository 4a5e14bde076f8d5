/*
 * Compiled single-simulation path of drill_plant.integrator.HybridIntegrator.
 *
 * The same algorithm as the vectorised numpy code, for a batch of one: classic
 * RK4 between switches, the guard checked after every step, a switch located
 * by the Illinois method on RK4 sub-steps from the start of the step, the mode
 * changed there and the rest of the step integrated. The numpy code stays the
 * reference (and the batched path); test_hybrid_core.py checks that both agree.
 *
 * State layout (drill_plant.model): X = [phi_0..phi_{N-1}, w_0..w_{N-1},
 * E_in, E_visc, E_fric], bodies table first, bit last. SI units.
 *
 * The string is a chain (drill_plant.model.DrillStringModel.chain): per link the
 * stiffness and damping, per body the viscous damping to ground and the regularised
 * side (wall-contact) friction. The right-hand side is O(N): field strings have N ~ 1,000.
 *
 * No numpy C API: arrays come through the buffer protocol.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "_control_laws.h"

#define MAX_EVENTS_PER_STEP 16
#define LOCATE_TOL 1e-13
#define LOCATE_MAX_ITER 80

enum { EVENT_SLIP_ONSET = 0, EVENT_STICK = 1, EVENT_REVERSE = 2, EVENT_SLIP = 3 };
enum { PHASE_STICK = 0, PHASE_STICK_TO_SLIP = 1, PHASE_SLIP = 2 };

/* one drill-string: the data of HybridIntegrator (per run in a batch) */
typedef struct {
    int n;                    /* bodies N */
    int m;                    /* state size 2N + 3 */
    const double *link_k, *link_c, *ground_c;   /* N-1 links, N bodies */
    const double *side_kinetic, *side_excess;   /* side friction per body [N m] */
    const double *inv_inertia;
    double bit_radius, mu_c, dmu, decay, tau_s_per_newton;
    double cb, kb, crb;       /* collar-bit damping, stiffness, bit viscous damping */
    double side_eps2, side_inv_v; /* regularisation speed^2, 1 / Stribeck speed */
    int has_side;
    double *work;             /* scratch: 8 state vectors + 2N */
} Model;

/* the scalars of a Model in the order of HybridIntegrator.core_arrays() */
#define MODEL_SCALARS 10
/* rows of the chain array, each N long: link_k, link_c (last entry unused), ground_c, side_kinetic,
 * side_excess (static minus kinetic) */
#define CHAIN_ROWS 5

static void model_init(Model *c, int n, const double *chain, const double *inv_inertia, const double *s,
                       double *work)
{
    c->n = n;
    c->m = 2 * n + 3;
    c->link_k = chain;
    c->link_c = chain + n;
    c->ground_c = chain + 2 * n;
    c->side_kinetic = chain + 3 * n;
    c->side_excess = chain + 4 * n;
    c->inv_inertia = inv_inertia;
    c->work = work;
    c->bit_radius = s[0]; c->mu_c = s[1]; c->dmu = s[2]; c->decay = s[3];
    c->tau_s_per_newton = s[4]; c->cb = s[5]; c->kb = s[6]; c->crb = s[7];
    c->side_eps2 = s[8] * s[8];
    c->side_inv_v = s[9] > 0.0 ? 1.0 / s[9] : 0.0;
    c->has_side = 0;
    for (int i = 0; i < n; i++)
        if (c->side_kinetic[i] != 0.0 || c->side_excess[i] != 0.0)
            c->has_side = 1;
}

typedef struct {
    PyObject_HEAD
    Model model;
    double *chain, *inv_inertia, *work;
} Core;

/* the mode and inputs held fixed over a step */
typedef struct {
    int stuck;
    double direction, torque, rw, tau_s;
} Mode;

static double reaction_torque(const Model *c, const double *x)
{
    int n = c->n;
    return c->cb * (x[2 * n - 2] - x[2 * n - 1]) + c->kb * (x[n - 2] - x[n - 1]) - c->crb * x[2 * n - 1];
}

static double slip_friction(const Model *c, const Mode *md, double wb)
{
    return md->direction * md->rw * (c->mu_c + c->dmu * exp(c->decay * md->direction * wb));
}

/* T_b of Eq. (2) in the current mode: a stuck bit carries tau_r up to tau_s (beyond it, it breaks
 * loose at once: the slip law at rest gives sgn(tau_r) tau_s); the same as friction.bit_torque */
static double bit_torque(const Model *c, const Mode *md, const double *x)
{
    if (!md->stuck)
        return slip_friction(c, md, x[2 * c->n - 1]);
    double tau_r = reaction_torque(c, x);
    if (fabs(tau_r) <= md->tau_s)
        return tau_r;
    return tau_r < 0.0 ? -md->tau_s : md->tau_s;
}

/* regularised Coulomb-Stribeck side friction on body i at speed w [N m] */
static double side_friction(const Model *c, int i, double w)
{
    double t = c->side_kinetic[i];
    if (c->side_excess[i] != 0.0)
        t += c->side_excess[i] * exp(-fabs(w) * c->side_inv_v);
    return t * w / sqrt(w * w + c->side_eps2);
}

static void rhs(const Model *c, const Mode *md, const double *x, double *dx)
{
    int n = c->n, n2 = 2 * n;
    const double *phi = x, *w = x + n;
    double *f = c->work + 8 * c->m;   /* internal torque on each body: springs, dampers, walls */
    double visc = 0.0, side_work = 0.0;
    for (int i = 0; i < n; i++) {
        double g = c->ground_c[i] * w[i];
        f[i] = -g;
        visc += g * w[i];
    }
    for (int e = 0; e < n - 1; e++) {
        double dw = w[e] - w[e + 1];
        double t = c->link_k[e] * (phi[e] - phi[e + 1]) + c->link_c[e] * dw;
        f[e] -= t;
        f[e + 1] += t;
        visc += c->link_c[e] * dw * dw;
    }
    if (c->has_side)
        for (int i = 0; i < n; i++)
            if (c->side_kinetic[i] != 0.0 || c->side_excess[i] != 0.0) {
                double t = side_friction(c, i, w[i]);
                f[i] -= t;
                side_work += t * w[i];
            }
    double wb = w[n - 1];
    double t_b = md->stuck ? f[n - 1] : slip_friction(c, md, wb);
    for (int i = 0; i < n; i++) {
        dx[i] = w[i];
        dx[n + i] = f[i] * c->inv_inertia[i];
    }
    dx[n] += md->torque * c->inv_inertia[0];
    dx[n2 - 1] -= t_b * c->inv_inertia[n - 1];
    if (md->stuck)
        dx[n2 - 1] = 0.0;
    dx[n2] = md->torque * w[0];
    dx[n2 + 1] = visc;
    dx[n2 + 2] = t_b * wb + side_work;
}

/* out = RK4 step of length h from x (out may not alias x) */
static void rk4(const Model *c, const Mode *md, const double *x, double h, double *out)
{
    int m = c->m;
    double *k1 = c->work, *k2 = k1 + m, *k3 = k2 + m, *k4 = k3 + m, *tmp = k4 + m;
    rhs(c, md, x, k1);
    for (int i = 0; i < m; i++) tmp[i] = x[i] + 0.5 * h * k1[i];
    rhs(c, md, tmp, k2);
    for (int i = 0; i < m; i++) tmp[i] = x[i] + 0.5 * h * k2[i];
    rhs(c, md, tmp, k3);
    for (int i = 0; i < m; i++) tmp[i] = x[i] + h * k3[i];
    rhs(c, md, tmp, k4);
    for (int i = 0; i < m; i++)
        out[i] = x[i] + (h / 6.0) * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
}

static double guard(const Model *c, const Mode *md, const double *x)
{
    if (md->stuck)
        return md->tau_s - fabs(reaction_torque(c, x));
    return md->direction * x[2 * c->n - 1];
}

/* mode change at a located event (x in place); returns whether the bit was stuck */
static int do_switch(const Model *c, Mode *md, double *x, int *kind)
{
    int was_stuck = md->stuck;
    double d0 = md->direction;
    if (!was_stuck)
        x[2 * c->n - 1] = 0.0;
    double tau_r = reaction_torque(c, x);
    int sticks = !was_stuck && fabs(tau_r) <= md->tau_s;
    md->stuck = sticks;
    if (!sticks)
        md->direction = tau_r < 0 ? -1.0 : 1.0;
    *kind = was_stuck ? EVENT_SLIP_ONSET : (sticks ? EVENT_STICK : (md->direction != d0 ? EVENT_REVERSE : EVENT_SLIP));
    return was_stuck;
}

static double locate(const Model *c, const Mode *md, const double *x0, double h, double g1, double *scratch)
{
    double lo = 0.0, hi = 1.0, glo = guard(c, md, x0), ghi = g1;
    int side = 0;
    if (glo < 0.0) glo = 0.0;
    for (int it = 0; it < LOCATE_MAX_ITER; it++) {
        if (hi - lo <= LOCATE_TOL)
            break;
        double denom = ghi - glo;
        double theta = denom != 0.0 ? hi - ghi * (hi - lo) / denom : 0.5 * (lo + hi);
        if (!(theta > lo && theta < hi))
            theta = 0.5 * (lo + hi);
        rk4(c, md, x0, theta * h, scratch);
        double g = guard(c, md, scratch);
        int neg = g < 0.0;
        if (neg && side == 1) glo *= 0.5;
        if (!neg && side == -1) ghi *= 0.5;
        if (neg) { hi = theta; ghi = g; }
        else { lo = theta; glo = g; }
        side = neg ? 1 : -1;
    }
    return hi;
}

static int add_event(PyObject *events, double t, int kind)
{
    static const char *names[] = {"slip_onset", "stick", "reverse", "slip"};
    if (events == NULL)
        return 0;
    PyObject *item = Py_BuildValue("(ds)", t, names[kind]);
    if (item == NULL)
        return -1;
    int rc = PyList_Append(events, item);
    Py_DECREF(item);
    return rc;
}

/*
 * One step of length h; *broke |= the bit broke loose; *overflow += 1 when the step held more
 * than MAX_EVENTS_PER_STEP switches (the rest of the step is then not integrated: the state
 * stays at the last switch, so the run must be reported). Returns -1 on a Python error.
 */
static int step(const Model *c, Mode *md, double *x, double h, double *time, int *broke, long *overflow,
                PyObject *events)
{
    int m = c->m, kind;
    double *x0 = c->work + 5 * m, *x1 = x0 + m, *scratch = x1 + m;
    if (md->stuck && fabs(reaction_torque(c, x)) > md->tau_s) {
        /* a WOB step or an initial condition may already exceed static friction */
        do_switch(c, md, x, &kind);
        *broke = 1;
        if (add_event(events, *time, kind) < 0) return -1;
    }
    rk4(c, md, x, h, x1);
    double g1 = guard(c, md, x1);
    if (g1 >= 0.0) {
        memcpy(x, x1, m * sizeof(double));
        *time += h;
        return 0;
    }
    double rem = h;
    int done = 0;
    memcpy(x0, x, m * sizeof(double));
    for (int e = 0; e < MAX_EVENTS_PER_STEP && !done; e++) {
        double theta = locate(c, md, x0, rem, g1, scratch);
        rk4(c, md, x0, theta * rem, x);
        double t_ev = *time + h - rem + theta * rem;
        *broke |= do_switch(c, md, x, &kind);
        if (add_event(events, t_ev, kind) < 0) return -1;
        rem = rem * (1.0 - theta);
        if (!(rem > 0.0)) {
            done = 1;
            break;
        }
        /* the rest of the step in the new mode; another switch is located likewise */
        memcpy(x0, x, m * sizeof(double));
        rk4(c, md, x0, rem, x1);
        g1 = guard(c, md, x1);
        if (g1 >= 0.0) {
            memcpy(x, x1, m * sizeof(double));
            done = 1;
        }
    }
    if (!done)
        *overflow += 1;
    *time += h;
    return 0;
}

/* advance one control period at constant torque and WOB (md carries them) */
static int advance_period(const Model *c, Mode *md, double *x, double *time, double duration, double max_step,
                          int *broke, long *overflow, PyObject *events)
{
    long n_steps = (long)ceil(duration / max_step - 1e-9);
    if (n_steps < 1) n_steps = 1;
    double h = duration / (double)n_steps;
    for (long s = 0; s < n_steps; s++)
        if (step(c, md, x, h, time, broke, overflow, events) < 0)
            return -1;
    return 0;
}

static int get_double_buffer(PyObject *obj, Py_buffer *view, Py_ssize_t size, int writable, const char *what)
{
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0)) < 0)
        return -1;
    if (view->itemsize != sizeof(double) || view->format == NULL || strcmp(view->format, "d") != 0
        || view->len != size * (Py_ssize_t)sizeof(double)) {
        PyErr_Format(PyExc_ValueError, "%s must be %zd contiguous float64 values", what, size);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

static void Core_dealloc(Core *self)
{
    free(self->chain);
    free(self->inv_inertia);
    free(self->work);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int Core_init(Core *self, PyObject *args, PyObject *kwds)
{
    static char *kwlist[] = {"inv_inertia", "chain", "scalars", NULL};
    PyObject *inv_obj, *coup_obj, *sc_obj;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "OOO", kwlist, &inv_obj, &coup_obj, &sc_obj))
        return -1;
    Py_buffer inv, coup, sc;
    if (PyObject_GetBuffer(inv_obj, &inv, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0)
        return -1;
    Py_ssize_t n = inv.len / (Py_ssize_t)sizeof(double);
    PyBuffer_Release(&inv);
    if (n < 3) {
        PyErr_SetString(PyExc_ValueError, "a drill-string has at least 3 bodies");
        return -1;
    }
    if (get_double_buffer(inv_obj, &inv, n, 0, "inv_inertia") < 0)
        return -1;
    if (get_double_buffer(coup_obj, &coup, CHAIN_ROWS * n, 0, "chain") < 0) {
        PyBuffer_Release(&inv);
        return -1;
    }
    if (get_double_buffer(sc_obj, &sc, MODEL_SCALARS, 0, "scalars") < 0) {
        PyBuffer_Release(&inv);
        PyBuffer_Release(&coup);
        return -1;
    }
    int m = 2 * (int)n + 3;
    free(self->inv_inertia);
    free(self->chain);
    free(self->work);
    self->inv_inertia = malloc(n * sizeof(double));
    self->chain = malloc(CHAIN_ROWS * n * sizeof(double));
    self->work = malloc((8 * m + 2 * n) * sizeof(double));
    if (!self->inv_inertia || !self->chain || !self->work) {
        PyBuffer_Release(&inv);
        PyBuffer_Release(&coup);
        PyBuffer_Release(&sc);
        PyErr_NoMemory();
        return -1;
    }
    memcpy(self->inv_inertia, inv.buf, n * sizeof(double));
    memcpy(self->chain, coup.buf, CHAIN_ROWS * n * sizeof(double));
    model_init(&self->model, (int)n, self->chain, self->inv_inertia, (const double *)sc.buf, self->work);
    PyBuffer_Release(&inv);
    PyBuffer_Release(&coup);
    PyBuffer_Release(&sc);
    return 0;
}

PyDoc_STRVAR(advance_doc,
"advance(x, stuck, direction, time, duration, step, torque, weight_on_bit, events=None)\n"
"--\n\n"
"Advance one simulation by duration [s] at constant torque [N m] and WOB [N].\n\n"
"The state is updated in place: x (2N+3 float64), stuck (1 bool), direction\n"
"(1 float64, +-1) and time (1 float64) are the rows of a HybridState batch of one.\n"
"events, a list or None, gets (time, kind) for every switch. Returns (phase,\n"
"bit_torque, overflows): the friction phase at the end, the friction torque T_b at\n"
"the end [N m] and the number of steps that held more switches than the integrator\n"
"locates in one step.");

static PyObject *Core_advance(Core *self, PyObject *args, PyObject *kwds)
{
    static char *kwlist[] = {"x", "stuck", "direction", "time", "duration", "step", "torque",
                             "weight_on_bit", "events", NULL};
    PyObject *x_obj, *stuck_obj, *dir_obj, *time_obj, *events = Py_None;
    double duration, max_step, torque, wob;
    const Model *c = &self->model;
    if (c->work == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "Core not initialised");
        return NULL;
    }
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "OOOOdddd|O", kwlist, &x_obj, &stuck_obj, &dir_obj, &time_obj,
                                     &duration, &max_step, &torque, &wob, &events))
        return NULL;
    if (events != Py_None && !PyList_Check(events)) {
        PyErr_SetString(PyExc_TypeError, "events must be a list or None");
        return NULL;
    }
    if (!(duration > 0.0) || !(max_step > 0.0) || !isfinite(duration) || !isfinite(max_step)) {
        PyErr_SetString(PyExc_ValueError, "duration and step must be finite and > 0");
        return NULL;
    }
    Py_buffer xb, sb, db, tb;
    if (get_double_buffer(x_obj, &xb, c->m, 1, "x") < 0)
        return NULL;
    if (PyObject_GetBuffer(stuck_obj, &sb, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | PyBUF_WRITABLE) < 0) {
        PyBuffer_Release(&xb);
        return NULL;
    }
    if (sb.len != 1 || sb.format == NULL || strcmp(sb.format, "?") != 0) {
        PyErr_SetString(PyExc_ValueError, "stuck must be one bool");
        PyBuffer_Release(&sb);
        PyBuffer_Release(&xb);
        return NULL;
    }
    if (get_double_buffer(dir_obj, &db, 1, 1, "direction") < 0) {
        PyBuffer_Release(&sb);
        PyBuffer_Release(&xb);
        return NULL;
    }
    if (get_double_buffer(time_obj, &tb, 1, 1, "time") < 0) {
        PyBuffer_Release(&db);
        PyBuffer_Release(&sb);
        PyBuffer_Release(&xb);
        return NULL;
    }
    double *x = (double *)xb.buf, *time = (double *)tb.buf;
    Mode md = {*(unsigned char *)sb.buf != 0, *(double *)db.buf, torque, c->bit_radius * wob,
               c->tau_s_per_newton * wob};
    int broke = 0;
    long overflow = 0;
    int rc = advance_period(c, &md, x, time, duration, max_step, &broke, &overflow,
                            events == Py_None ? NULL : events);
    *(unsigned char *)sb.buf = (unsigned char)md.stuck;
    *(double *)db.buf = md.direction;
    double t_b = bit_torque(c, &md, x);
    int phase = md.stuck ? PHASE_STICK : (broke ? PHASE_STICK_TO_SLIP : PHASE_SLIP);
    PyBuffer_Release(&tb);
    PyBuffer_Release(&db);
    PyBuffer_Release(&sb);
    PyBuffer_Release(&xb);
    if (rc < 0)
        return NULL;
    return Py_BuildValue("(idl)", phase, t_b, overflow);
}

PyDoc_STRVAR(bit_torque_doc,
"bit_torque(x, stuck, direction, weight_on_bit)\n"
"--\n\n"
"Friction torque T_b [N m] of Eq. (2) in the given mode (the one definition: a stuck\n"
"bit carries tau_r up to tau_s, a slipping one the slip law).");

static PyObject *Core_bit_torque(Core *self, PyObject *args)
{
    PyObject *x_obj;
    int stuck;
    double direction, wob;
    const Model *c = &self->model;
    if (!PyArg_ParseTuple(args, "Opdd", &x_obj, &stuck, &direction, &wob))
        return NULL;
    Py_buffer xb;
    if (get_double_buffer(x_obj, &xb, c->m, 0, "x") < 0)
        return NULL;
    Mode md = {stuck, direction, 0.0, c->bit_radius * wob, c->tau_s_per_newton * wob};
    double t_b = bit_torque(c, &md, (const double *)xb.buf);
    PyBuffer_Release(&xb);
    return PyFloat_FromDouble(t_b);
}

static PyMethodDef Core_methods[] = {
    {"advance", (PyCFunction)(void (*)(void))Core_advance, METH_VARARGS | METH_KEYWORDS, advance_doc},
    {"bit_torque", (PyCFunction)Core_bit_torque, METH_VARARGS, bit_torque_doc},
    {NULL, NULL, 0, NULL},
};

/* ---------------------------------------------------------------- control laws, one run */

static int law_buffers(int kind, PyObject *p_obj, PyObject *z_obj, Py_buffer *pb, Py_buffer *zb)
{
    if (kind < 0 || kind >= LAW_COUNT) {
        PyErr_Format(PyExc_ValueError, "unknown law kind %d", kind);
        return -1;
    }
    if (get_double_buffer(p_obj, pb, LAW_PARAM_SIZE, 0, "law parameters") < 0)
        return -1;
    if (get_double_buffer(z_obj, zb, LAW_STATE_SIZE, 1, "law state") < 0) {
        PyBuffer_Release(pb);
        return -1;
    }
    return 0;
}

PyDoc_STRVAR(law_reset_doc,
"law_reset(kind, params, state, time, table_speed, table_twist, pipe_speed, bit_speed, table_angle, applied_torque)\n"
"--\n\n"
"Activate a law at time [s]: its integrals restart there (state is updated in place).");

static PyObject *py_law_reset(PyObject *mod, PyObject *args)
{
    int kind;
    PyObject *p_obj, *z_obj;
    double t, mv[5], applied;
    if (!PyArg_ParseTuple(args, "iOOdddddd" "d", &kind, &p_obj, &z_obj, &t, &mv[0], &mv[1], &mv[2], &mv[3],
                          &mv[4], &applied))
        return NULL;
    Py_buffer pb, zb;
    if (law_buffers(kind, p_obj, z_obj, &pb, &zb) < 0)
        return NULL;
    law_reset(kind, (const double *)pb.buf, (double *)zb.buf, t, mv, applied);
    PyBuffer_Release(&zb);
    PyBuffer_Release(&pb);
    Py_RETURN_NONE;
}

PyDoc_STRVAR(law_update_doc,
"law_update(kind, params, state, time, table_speed, table_twist, pipe_speed, bit_speed, table_angle, finite)\n"
"--\n\n"
"One control instant of a law (state updated in place). Returns (torque [N m],\n"
"sliding_surface, equivalent, switching, input_rejected).");

static PyObject *py_law_update(PyObject *mod, PyObject *args)
{
    int kind, finite;
    PyObject *p_obj, *z_obj;
    double t, mv[5];
    if (!PyArg_ParseTuple(args, "iOOddddddp", &kind, &p_obj, &z_obj, &t, &mv[0], &mv[1], &mv[2], &mv[3],
                          &mv[4], &finite))
        return NULL;
    Py_buffer pb, zb;
    if (law_buffers(kind, p_obj, z_obj, &pb, &zb) < 0)
        return NULL;
    LawOutput out;
    law_update(kind, (const double *)pb.buf, (double *)zb.buf, t, mv, finite, &out);
    PyBuffer_Release(&zb);
    PyBuffer_Release(&pb);
    return Py_BuildValue("(ddddO)", out.torque, out.sliding_surface, out.equivalent, out.switching,
                         out.rejected ? Py_True : Py_False);
}

/* ---------------------------------------------------------------- batched closed loop */

enum { FLAG_LAW_REJECTED = 1, FLAG_DRIVE_SATURATED = 2, FLAG_EVENTS_OVERFLOW = 4 };
enum { STATUS_OK = 0, STATUS_DIVERGED = 1 };

typedef struct {
    const char *name;
    PyObject *obj;
    const char *format;  /* "d" or "b" */
    Py_ssize_t count;
    int writable;
    Py_buffer view;
    int held;
} Arg;

static int take_buffer(Arg *a)
{
    if (PyObject_GetBuffer(a->obj, &a->view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (a->writable ? PyBUF_WRITABLE : 0)) < 0)
        return -1;
    a->held = 1;
    Py_ssize_t itemsize = a->format[0] == 'd' ? (Py_ssize_t)sizeof(double) : 1;
    if (a->view.itemsize != itemsize || a->view.format == NULL || strcmp(a->view.format, a->format) != 0
        || a->view.len != a->count * itemsize) {
        PyErr_Format(PyExc_ValueError, "%s must be %zd contiguous values of format %s", a->name, a->count, a->format);
        return -1;
    }
    return 0;
}

PyDoc_STRVAR(closed_loop_doc,
"closed_loop(**arrays)\n"
"--\n\n"
"Advance B independent closed loops through n_periods control cycles (see\n"
"drill_plant.closed_loop.run_batch, which builds and checks every argument).\n"
"Each cycle at period index k: WOB events due, controller activation due (reset\n"
"from the measurement and the torque acting), the active law's command, drive\n"
"saturation, record (every record_every periods), integration of one period with\n"
"that torque held. With lean, a row holds only what the atlas's metrics read: rec_states\n"
"two columns (table speed, bit speed), rec_applied and rec_phase; the other records are\n"
"empty arrays and not written. A run whose state stops being finite is rolled back to its last\n"
"state, marked diverged and stopped; the others go on. The GIL is released.");

static PyObject *py_closed_loop(PyObject *mod, PyObject *args, PyObject *kwds)
{
    static char *kwlist[] = {
        "n_bodies", "batch", "n_periods", "k_start", "period", "max_step", "record_every",
        "wob_slots", "law_slots", "activation_slots",
        "inv_inertia", "chain", "scalars", "x", "stuck", "direction", "applied", "phase",
        "drive_min", "drive_max",
        "wob", "wob_index", "wob_value", "wob_next",
        "law_kind", "law_params", "law_state", "active", "act_index", "act_slot", "act_next",
        "status", "stop_index", "overflows",
        "rec_states", "rec_command", "rec_applied", "rec_bit_torque", "rec_wob", "rec_diag",
        "rec_phase", "rec_active", "rec_flags", "last_out", "resume", "rec_rows", "rec_offset",
        "delay_periods", "delay_first", "delay_buf", "delay_cap", "lean", NULL};
    int n, batch, n_wob, n_law, n_act, resume, lean = 0;
    long rec_rows, rec_offset, delay_cap;
    long n_periods, k_start, rec_every;
    double period, max_step;
    PyObject *o[37];
    if (!PyArg_ParseTupleAndKeywords(
            args, kwds, "iillddliii" "OOOOOOOOOOOOOOOOOOOOOOOOOOOOOOOOOOpll" "OOOl|p", kwlist,
            &n, &batch, &n_periods, &k_start, &period, &max_step, &rec_every, &n_wob, &n_law, &n_act,
            &o[0], &o[1], &o[2], &o[3], &o[4], &o[5], &o[6], &o[7], &o[8], &o[9], &o[10], &o[11], &o[12],
            &o[13], &o[14], &o[15], &o[16], &o[17], &o[18], &o[19], &o[20], &o[21], &o[22], &o[23], &o[24],
            &o[25], &o[26], &o[27], &o[28], &o[29], &o[30], &o[31], &o[32], &o[33], &resume, &rec_rows, &rec_offset, &o[34], &o[35], &o[36], &delay_cap, &lean))
        return NULL;
    if (n < 3 || batch < 1 || n_periods < 0 || rec_every < 1 || n_wob < 0 || n_law < 1 || n_act < 0
        || !(period > 0.0) || !(max_step > 0.0) || !isfinite(period) || !isfinite(max_step)) {
        PyErr_SetString(PyExc_ValueError, "closed_loop: bad sizes, period or step");
        return NULL;
    }
    if (rec_offset < 0 || rec_rows < rec_offset + n_periods / (rec_every > 0 ? rec_every : 1) + 1) {
        PyErr_SetString(PyExc_ValueError, "closed_loop: the records hold too few rows");
        return NULL;
    }
    Py_ssize_t B = batch, N = n, M = 2 * n + 3, K = rec_rows;
    /* a lean row: table and bit speed, applied torque, phase (full: every record) */
    Py_ssize_t MR = lean ? 2 : M, KF = lean ? 0 : K;
    Py_ssize_t E = n_wob > 0 ? n_wob : 1, L = n_law, A = n_act > 0 ? n_act : 1;
    if (delay_cap < 1) {
        PyErr_SetString(PyExc_ValueError, "closed_loop: delay_cap must be >= 1");
        return NULL;
    }
    Arg a[37] = {
        {"inv_inertia", o[0], "d", B * N, 0}, {"chain", o[1], "d", B * CHAIN_ROWS * N, 0},
        {"scalars", o[2], "d", B * MODEL_SCALARS, 0}, {"x", o[3], "d", B * M, 1},
        {"stuck", o[4], "b", B, 1}, {"direction", o[5], "d", B, 1}, {"applied", o[6], "d", B, 1},
        {"phase", o[7], "b", B, 1}, {"drive_min", o[8], "d", B, 0}, {"drive_max", o[9], "d", B, 0},
        {"wob", o[10], "d", B, 1}, {"wob_index", o[11], "d", B * E, 0}, {"wob_value", o[12], "d", B * E, 0},
        {"wob_next", o[13], "d", B, 1},
        {"law_kind", o[14], "b", B * L, 0}, {"law_params", o[15], "d", B * L * LAW_PARAM_SIZE, 0},
        {"law_state", o[16], "d", B * L * LAW_STATE_SIZE, 1}, {"active", o[17], "b", B, 1},
        {"act_index", o[18], "d", B * A, 0}, {"act_slot", o[19], "b", B * A, 0}, {"act_next", o[20], "d", B, 1},
        {"status", o[21], "b", B, 1}, {"stop_index", o[22], "d", B, 1}, {"overflows", o[23], "d", B, 1},
        {"rec_states", o[24], "d", B * K * MR, 1}, {"rec_command", o[25], "d", B * KF, 1},
        {"rec_applied", o[26], "d", B * K, 1}, {"rec_bit_torque", o[27], "d", B * KF, 1},
        {"rec_wob", o[28], "d", B * KF, 1}, {"rec_diag", o[29], "d", B * KF * 3, 1},
        {"rec_phase", o[30], "b", B * K, 1}, {"rec_active", o[31], "b", B * KF, 1},
        {"rec_flags", o[32], "b", B * KF, 1}, {"last_out", o[33], "d", B * 5, 1},
        {"delay_periods", o[34], "d", B, 0}, {"delay_first", o[35], "d", B, 1},
        {"delay_buf", o[36], "d", B * delay_cap, 1},
    };
    int ok = 1;
    for (int i = 0; i < 37 && ok; i++)
        ok = take_buffer(&a[i]) == 0;
    double *work = ok ? malloc((9 * M + 2 * N) * sizeof(double)) : NULL;
    if (ok && work == NULL) {
        PyErr_NoMemory();
        ok = 0;
    }
    if (ok) {
        const double *inv = a[0].view.buf, *coup = a[1].view.buf, *scal = a[2].view.buf;
        double *X = a[3].view.buf, *dir = a[5].view.buf, *applied = a[6].view.buf;
        signed char *stuck = a[4].view.buf, *phase = a[7].view.buf;
        const double *dmin = a[8].view.buf, *dmax = a[9].view.buf;
        double *wob = a[10].view.buf, *wob_next = a[13].view.buf;
        const double *wob_index = a[11].view.buf, *wob_value = a[12].view.buf;
        const signed char *law_kind = a[14].view.buf;
        const double *law_params = a[15].view.buf;
        double *law_state = a[16].view.buf, *act_next = a[20].view.buf;
        signed char *active = a[17].view.buf;
        const double *act_index = a[18].view.buf;
        const signed char *act_slot = a[19].view.buf;
        signed char *status = a[21].view.buf;
        double *stop_index = a[22].view.buf, *overflows = a[23].view.buf;
        double *r_states = a[24].view.buf, *r_cmd = a[25].view.buf, *r_app = a[26].view.buf,
               *r_tb = a[27].view.buf, *r_wob = a[28].view.buf, *r_diag = a[29].view.buf;
        signed char *r_phase = a[30].view.buf, *r_active = a[31].view.buf, *r_flags = a[32].view.buf;
        double *last_out = a[33].view.buf; /* per run: command, s, u_eq, u_sw, flags of the last cycle */
        const double *delay_periods = a[34].view.buf;
        double *delay_first = a[35].view.buf, *delay_buf = a[36].view.buf;
        Py_BEGIN_ALLOW_THREADS
        double *saved = work + 8 * M + 2 * N; /* the state before a period, for a rollback */
        for (Py_ssize_t b = 0; b < B; b++) {
            if (status[b] != STATUS_OK)
                continue;
            Model c;
            model_init(&c, n, coup + b * CHAIN_ROWS * N, inv + b * N, scal + b * MODEL_SCALARS, work);
            double *x = X + b * M;
            Mode md = {stuck[b] != 0, dir[b], applied[b], 0.0, 0.0};
            long en = (long)wob_next[b], an = (long)act_next[b];
            for (long j = 0; j <= n_periods; j++) {
                long k = k_start + j;
                double t = (double)k * period;
                int flags = 0;
                LawOutput out = {applied[b], 0.0, 0.0, 0.0, 0};
                double u;
                if (j == 0 && resume) {
                    /* cycle k was evaluated at the end of the previous call: its command stands */
                    double *lo = last_out + 5 * b;
                    out.torque = lo[0]; out.sliding_surface = lo[1]; out.equivalent = lo[2]; out.switching = lo[3];
                    flags = (int)lo[4];
                    u = applied[b];
                } else {
                    while (en < n_wob && wob_index[b * E + en] <= (double)k)
                        wob[b] = wob_value[b * E + en++];
                    while (an < n_act && act_index[b * A + an] <= (double)k) {
                        int slot = act_slot[b * A + an++];
                        if (slot != active[b]) {
                            active[b] = (signed char)slot;
                            double mv[5] = {x[N], x[0] - x[1], x[N + 1], x[2 * N - 1], x[0]};
                            law_reset(law_kind[b * L + slot], law_params + (b * L + slot) * LAW_PARAM_SIZE,
                                      law_state + (b * L + slot) * LAW_STATE_SIZE, t, mv, applied[b]);
                        }
                    }
                    if (active[b] >= 0) {
                        int slot = active[b];
                        double mv[5] = {x[N], x[0] - x[1], x[N + 1], x[2 * N - 1], x[0]};
                        law_update(law_kind[b * L + slot], law_params + (b * L + slot) * LAW_PARAM_SIZE,
                                   law_state + (b * L + slot) * LAW_STATE_SIZE, t, mv, 1, &out);
                    }
                    /* actuator dead time of d periods: the command of cycle k - d acts (the torque
                     * acting is held until the first command arrives), as PlantRuntime does */
                    double target = out.torque;
                    long d = (long)delay_periods[b];
                    if (d > 0) {
                        double *ring = delay_buf + b * delay_cap;
                        if (isnan(delay_first[b])) delay_first[b] = (double)k;
                        ring[k % delay_cap] = out.torque;
                        target = (double)(k - d) >= delay_first[b] ? ring[(k - d) % delay_cap] : applied[b];
                    }
                    u = target;
                    if (u < dmin[b]) u = dmin[b];
                    if (u > dmax[b]) u = dmax[b];
                    if (out.rejected) flags |= FLAG_LAW_REJECTED;
                    if (u != target) flags |= FLAG_DRIVE_SATURATED;
                    double *lo = last_out + 5 * b;
                    lo[0] = out.torque; lo[1] = out.sliding_surface; lo[2] = out.equivalent; lo[3] = out.switching;
                    lo[4] = flags;
                    /* the torque acting from t_k (a rollback keeps the previous one) */
                    if (j == n_periods)
                        applied[b] = u;
                }
                md.rw = c.bit_radius * wob[b];
                md.tau_s = c.tau_s_per_newton * wob[b];
                if (j % rec_every == 0 && lean) {
                    Py_ssize_t r = b * K + rec_offset + j / rec_every;
                    r_states[2 * r] = x[N];
                    r_states[2 * r + 1] = x[2 * N - 1];
                    r_app[r] = u;
                    r_phase[r] = phase[b];
                } else if (j % rec_every == 0) {
                    Py_ssize_t r = b * K + rec_offset + j / rec_every;
                    memcpy(r_states + r * M, x, M * sizeof(double));
                    r_cmd[r] = out.torque;
                    r_app[r] = u;
                    r_tb[r] = bit_torque(&c, &md, x);
                    r_wob[r] = wob[b];
                    r_diag[3 * r] = out.sliding_surface;
                    r_diag[3 * r + 1] = out.equivalent;
                    r_diag[3 * r + 2] = out.switching;
                    r_phase[r] = phase[b];
                    r_active[r] = active[b];
                    r_flags[r] = (signed char)(flags | (r_flags[r] & FLAG_EVENTS_OVERFLOW));
                }
                if (j == n_periods)
                    break;
                memcpy(saved, x, M * sizeof(double));
                int was_stuck = md.stuck;
                double was_dir = md.direction, time = t;
                int broke = 0;
                long overflow = 0;
                md.torque = u;
                advance_period(&c, &md, x, &time, period, max_step, &broke, &overflow, NULL);
                int finite = 1;
                for (Py_ssize_t i = 0; i < M && finite; i++)
                    finite = isfinite(x[i]);
                if (!finite) {
                    /* roll back to the last finite state (its time is t_k) and stop this run */
                    memcpy(x, saved, M * sizeof(double));
                    md.stuck = was_stuck;
                    md.direction = was_dir;
                    status[b] = STATUS_DIVERGED;
                    stop_index[b] = (double)k;
                    break;
                }
                applied[b] = u;
                if (overflow) {
                    overflows[b] += (double)overflow;
                    long jn = j + 1;
                    if (jn % rec_every == 0 && !lean)
                        r_flags[b * K + rec_offset + jn / rec_every] |= FLAG_EVENTS_OVERFLOW;
                }
                phase[b] = (signed char)(md.stuck ? PHASE_STICK : (broke ? PHASE_STICK_TO_SLIP : PHASE_SLIP));
            }
            if (status[b] == STATUS_OK)
                stop_index[b] = (double)(k_start + n_periods);
            stuck[b] = (signed char)md.stuck;
            dir[b] = md.direction;
            wob_next[b] = (double)en;
            act_next[b] = (double)an;
        }
        Py_END_ALLOW_THREADS
    }
    free(work);
    for (int i = 0; i < 37; i++)
        if (a[i].held)
            PyBuffer_Release(&a[i].view);
    if (!ok)
        return NULL;
    Py_RETURN_NONE;
}

#include "_batch_steps.h"

static PyMethodDef module_methods[] = {
    {"law_reset", (PyCFunction)py_law_reset, METH_VARARGS, law_reset_doc},
    {"law_update", (PyCFunction)py_law_update, METH_VARARGS, law_update_doc},
    {"closed_loop", (PyCFunction)(void (*)(void))py_closed_loop, METH_VARARGS | METH_KEYWORDS, closed_loop_doc},
    {"sensed_step", (PyCFunction)py_sensed_step, METH_VARARGS, sensed_step_doc},
    {"covariance_step", (PyCFunction)py_covariance_step, METH_VARARGS, covariance_step_doc},
    {"state_pass", (PyCFunction)py_state_pass, METH_VARARGS, state_pass_doc},
    {"covariance_pass", (PyCFunction)py_covariance_pass, METH_VARARGS, covariance_pass_doc},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject CoreType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "drill_plant._hybrid_core.Core",
    .tp_doc = PyDoc_STR("Compiled hybrid RK4 stepper of one drill-string (see drill_plant.integrator)."),
    .tp_basicsize = sizeof(Core),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Core_init,
    .tp_dealloc = (destructor)Core_dealloc,
    .tp_methods = Core_methods,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_hybrid_core",
    "Compiled hybrid integrator, control laws and batched closed loop (drill_plant.closed_loop).", -1, module_methods,
};

PyMODINIT_FUNC PyInit__hybrid_core(void)
{
    if (PyType_Ready(&CoreType) < 0)
        return NULL;
    PyObject *mod = PyModule_Create(&module);
    if (mod == NULL)
        return NULL;
    Py_INCREF(&CoreType);
    if (PyModule_AddObject(mod, "Core", (PyObject *)&CoreType) < 0) {
        Py_DECREF(&CoreType);
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}
