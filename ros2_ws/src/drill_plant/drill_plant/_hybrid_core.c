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
 * No numpy C API: arrays come through the buffer protocol.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MAX_EVENTS_PER_STEP 16
#define LOCATE_TOL 1e-13
#define LOCATE_MAX_ITER 80

enum { EVENT_SLIP_ONSET = 0, EVENT_STICK = 1, EVENT_REVERSE = 2, EVENT_SLIP = 3 };
enum { PHASE_STICK = 0, PHASE_STICK_TO_SLIP = 1, PHASE_SLIP = 2 };

typedef struct {
    PyObject_HEAD
    int n;              /* bodies N */
    int m;              /* state size 2N + 3 */
    double *coupling;   /* (2N, 2N) row-major: y = x[:2N] @ coupling */
    double *inv_inertia;
    double bit_radius, mu_c, dmu, decay, tau_s_per_newton;
    double cb, kb, crb; /* collar-bit damping, stiffness, bit viscous damping */
    double *work;       /* scratch: 8 state vectors + 2N */
} Core;

/* the mode and inputs held fixed over a step */
typedef struct {
    int stuck;
    double direction, torque, rw, tau_s;
} Mode;

static double reaction_torque(const Core *c, const double *x)
{
    int n = c->n;
    return c->cb * (x[2 * n - 2] - x[2 * n - 1]) + c->kb * (x[n - 2] - x[n - 1]) - c->crb * x[2 * n - 1];
}

static double slip_friction(const Core *c, const Mode *md, double wb)
{
    return md->direction * md->rw * (c->mu_c + c->dmu * exp(c->decay * md->direction * wb));
}

static void rhs(const Core *c, const Mode *md, const double *x, double *dx)
{
    int n = c->n, n2 = 2 * n;
    double *y = c->work + 8 * c->m;
    for (int j = 0; j < n2; j++) {
        double s = 0.0;
        for (int i = 0; i < n2; i++)
            s += x[i] * c->coupling[i * n2 + j];
        y[j] = s;
    }
    double wb = x[n2 - 1];
    double t_b = md->stuck ? y[n - 1] : slip_friction(c, md, wb);
    for (int i = 0; i < n; i++) {
        dx[i] = x[n + i];
        dx[n + i] = y[i] * c->inv_inertia[i];
    }
    dx[n] += md->torque * c->inv_inertia[0];
    dx[n2 - 1] -= t_b * c->inv_inertia[n - 1];
    if (md->stuck)
        dx[n2 - 1] = 0.0;
    dx[n2] = md->torque * x[n];
    double visc = 0.0;
    for (int i = 0; i < n; i++)
        visc += y[n + i] * x[n + i];
    dx[n2 + 1] = visc;
    dx[n2 + 2] = t_b * wb;
}

/* out = RK4 step of length h from x (out may not alias x) */
static void rk4(const Core *c, const Mode *md, const double *x, double h, double *out)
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

static double guard(const Core *c, const Mode *md, const double *x)
{
    if (md->stuck)
        return md->tau_s - fabs(reaction_torque(c, x));
    return md->direction * x[2 * c->n - 1];
}

/* mode change at a located event (x in place); returns whether the bit was stuck */
static int do_switch(const Core *c, Mode *md, double *x, int *kind)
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

static double locate(const Core *c, const Mode *md, const double *x0, double h, double g1, double *scratch)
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

/* one step of length h; *broke |= the bit broke loose. Returns -1 on a Python error. */
static int step(const Core *c, Mode *md, double *x, double h, double *time, int *broke, PyObject *events)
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
    memcpy(x0, x, m * sizeof(double));
    for (int e = 0; e < MAX_EVENTS_PER_STEP; e++) {
        double theta = locate(c, md, x0, rem, g1, scratch);
        rk4(c, md, x0, theta * rem, x);
        double t_ev = *time + h - rem + theta * rem;
        *broke |= do_switch(c, md, x, &kind);
        if (add_event(events, t_ev, kind) < 0) return -1;
        rem = rem * (1.0 - theta);
        if (!(rem > 0.0))
            break;
        /* the rest of the step in the new mode; another switch is located likewise */
        memcpy(x0, x, m * sizeof(double));
        rk4(c, md, x0, rem, x1);
        g1 = guard(c, md, x1);
        if (g1 >= 0.0) {
            memcpy(x, x1, m * sizeof(double));
            break;
        }
    }
    *time += h;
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
    free(self->coupling);
    free(self->inv_inertia);
    free(self->work);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int Core_init(Core *self, PyObject *args, PyObject *kwds)
{
    static char *kwlist[] = {"inv_inertia", "coupling", "bit_radius", "mu_c", "dmu", "decay",
                             "tau_s_per_newton", "collar_bit_damping", "collar_bit_stiffness",
                             "bit_viscous_damping", NULL};
    PyObject *inv_obj, *coup_obj;
    double br, mu_c, dmu, decay, tps, cb, kb, crb;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "OOdddddddd", kwlist, &inv_obj, &coup_obj, &br, &mu_c,
                                     &dmu, &decay, &tps, &cb, &kb, &crb))
        return -1;
    Py_buffer inv, coup;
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
    if (get_double_buffer(coup_obj, &coup, 4 * n * n, 0, "coupling") < 0) {
        PyBuffer_Release(&inv);
        return -1;
    }
    self->n = (int)n;
    self->m = 2 * (int)n + 3;
    self->inv_inertia = malloc(n * sizeof(double));
    self->coupling = malloc(4 * n * n * sizeof(double));
    self->work = malloc((8 * self->m + 2 * n) * sizeof(double));
    if (!self->inv_inertia || !self->coupling || !self->work) {
        PyBuffer_Release(&inv);
        PyBuffer_Release(&coup);
        PyErr_NoMemory();
        return -1;
    }
    memcpy(self->inv_inertia, inv.buf, n * sizeof(double));
    memcpy(self->coupling, coup.buf, 4 * n * n * sizeof(double));
    PyBuffer_Release(&inv);
    PyBuffer_Release(&coup);
    self->bit_radius = br;
    self->mu_c = mu_c;
    self->dmu = dmu;
    self->decay = decay;
    self->tau_s_per_newton = tps;
    self->cb = cb;
    self->kb = kb;
    self->crb = crb;
    return 0;
}

PyDoc_STRVAR(advance_doc,
"advance(x, stuck, direction, time, duration, step, torque, weight_on_bit, events=None)\n"
"--\n\n"
"Advance one simulation by duration [s] at constant torque [N m] and WOB [N].\n\n"
"The state is updated in place: x (2N+3 float64), stuck (1 bool), direction\n"
"(1 float64, +-1) and time (1 float64) are the rows of a HybridState batch of one.\n"
"events, a list or None, gets (time, kind) for every switch. Returns (phase,\n"
"bit_torque): the friction phase at the end and the friction torque T_b at the\n"
"end [N m].");

static PyObject *Core_advance(Core *self, PyObject *args, PyObject *kwds)
{
    static char *kwlist[] = {"x", "stuck", "direction", "time", "duration", "step", "torque",
                             "weight_on_bit", "events", NULL};
    PyObject *x_obj, *stuck_obj, *dir_obj, *time_obj, *events = Py_None;
    double duration, max_step, torque, wob;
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
    if (get_double_buffer(x_obj, &xb, self->m, 1, "x") < 0)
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
    Mode md = {*(unsigned char *)sb.buf != 0, *(double *)db.buf, torque, self->bit_radius * wob,
               self->tau_s_per_newton * wob};
    long n_steps = (long)ceil(duration / max_step - 1e-9);
    if (n_steps < 1) n_steps = 1;
    double h = duration / (double)n_steps;
    int broke = 0, rc = 0;
    PyObject *ev = events == Py_None ? NULL : events;
    for (long s = 0; s < n_steps && rc == 0; s++)
        rc = step(self, &md, x, h, time, &broke, ev);
    *(unsigned char *)sb.buf = (unsigned char)md.stuck;
    *(double *)db.buf = md.direction;
    double t_b = md.stuck ? reaction_torque(self, x) : slip_friction(self, &md, x[2 * self->n - 1]);
    int phase = md.stuck ? PHASE_STICK : (broke ? PHASE_STICK_TO_SLIP : PHASE_SLIP);
    PyBuffer_Release(&tb);
    PyBuffer_Release(&db);
    PyBuffer_Release(&sb);
    PyBuffer_Release(&xb);
    if (rc < 0)
        return NULL;
    return Py_BuildValue("(id)", phase, t_b);
}

static PyMethodDef Core_methods[] = {
    {"advance", (PyCFunction)(void (*)(void))Core_advance, METH_VARARGS | METH_KEYWORDS, advance_doc},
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
    "Compiled single-simulation path of drill_plant.integrator.HybridIntegrator.", -1, NULL,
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
