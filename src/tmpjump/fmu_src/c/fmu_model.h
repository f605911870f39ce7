/*
 * fmu_model.h -- the contract between the FMI glue (written once: fmu_instance.c, fmu_fmi2.c,
 * fmu_fmi3.c) and a model (model_springdamper.c or model_jumper.c; exactly one per FMU).
 *
 * A model provides its generated variable table (<Model>_variables.h, made from
 * src/tmpjump/fmi/interface.py at build time), one plain data block whose first member is the
 * struct of all variable values, and the hooks declared at the end of this file. The glue does
 * everything else: the FMI state machine, get/set by value reference through the table, start
 * values, bounds, logging, FMU state snapshots and serialization, directional derivatives.
 *
 * The data block holds no pointers: a memcpy of it is a complete snapshot of the model.
 */
#ifndef FMU_MODEL_H
#define FMU_MODEL_H

#include <stddef.h>

/* FMI status codes: the same numbers in FMI 2 and FMI 3. */
typedef enum tmp_fmi_status {
    TMP_FMI_OK = 0,
    TMP_FMI_WARNING = 1,
    TMP_FMI_DISCARD = 2,
    TMP_FMI_ERROR = 3,
    TMP_FMI_FATAL = 4
} tmp_fmi_status;

enum { TMP_TYPE_REAL = 0, TMP_TYPE_INTEGER = 1, TMP_TYPE_BOOLEAN = 2, TMP_TYPE_ENUMERATION = 3 };
enum {
    TMP_CAUSALITY_INDEPENDENT = 0,
    TMP_CAUSALITY_PARAMETER = 1,
    TMP_CAUSALITY_CALCULATED_PARAMETER = 2,
    TMP_CAUSALITY_INPUT = 3,
    TMP_CAUSALITY_OUTPUT = 4,
    TMP_CAUSALITY_LOCAL = 5
};
enum { TMP_VARIABILITY_FIXED = 0, TMP_VARIABILITY_TUNABLE = 1, TMP_VARIABILITY_DISCRETE = 2, TMP_VARIABILITY_CONTINUOUS = 3 };

/* Interfaces of an instance. */
enum { TMP_MODEL_EXCHANGE = 0, TMP_CO_SIMULATION = 1 };

/* One row of the generated variable table. Values live in the model's values struct at
 * `offset`: double for Real, int for Integer, Boolean and Enumeration. */
typedef struct tmp_variable {
    unsigned vr;
    const char *name;
    int type;
    int causality;
    int variability;
    size_t offset;
    int has_start;
    double start;
    int has_min;
    double min;
    int has_max;
    double max;
    const char *unit;         /* SI unit, "" for none */
    const char *display_unit; /* preferred display unit ("mm", "deg", "g"), "" for none */
    double display_factor;    /* display value = display_factor * SI value (1 for none) */
} tmp_variable;

/* What the glue needs to know about the model of this FMU. */
typedef struct tmp_model_info {
    const char *identifier;          /* modelIdentifier */
    const char *instantiation_token; /* FMI 2 guid / FMI 3 instantiationToken */
    const tmp_variable *variables;   /* indexed by value reference */
    size_t n_variables;
    const unsigned *state_vrs;       /* continuous states, in state-vector order */
    const unsigned *derivative_vrs;  /* their derivatives, same order */
    const double *state_nominals;
    size_t n_states;
    const unsigned *event_indicator_vrs;
    size_t n_event_indicators;
    const char *const *log_categories;
    size_t n_log_categories;
    size_t data_size;                /* size of the model's data block (values struct first) */
} tmp_model_info;

/* Log categories: indices into the generated category list, which begins with these. */
enum {
    TMP_LOG_EVENTS = 0,
    TMP_LOG_STATUS_WARNING = 1,
    TMP_LOG_STATUS_DISCARD = 2,
    TMP_LOG_STATUS_ERROR = 3,
    TMP_LOG_CALLS = 4
};

/* FMI states of an instance (bit flags, so that a set of allowed states is a mask). */
enum {
    TMP_STATE_INSTANTIATED = 1 << 0,
    TMP_STATE_INITIALIZATION = 1 << 1,
    TMP_STATE_EVENT = 1 << 2,
    TMP_STATE_CONTINUOUS_TIME = 1 << 3,
    TMP_STATE_STEP = 1 << 4,
    TMP_STATE_TERMINATED = 1 << 5,
    TMP_STATE_ERROR = 1 << 6,
    TMP_STATE_INTERMEDIATE_UPDATE = 1 << 7, /* FMI 3 CS: inside the master's intermediate-update callback */
    /* Co-Simulation after doStep returned Discard (FMI 2 "stepFailed"): only getters, FMU
     * state get/set/serialize, terminate, reset and freeInstance are allowed. */
    TMP_STATE_STEP_DISCARDED = 1 << 8
};

/* The part of an instance that an FMU state snapshot holds besides the model data block. */
typedef struct tmp_core {
    int state;                 /* TMP_STATE_* */
    double time;               /* s */
    double start_time, stop_time, tolerance;
    int stop_time_defined, tolerance_defined;
    int parameters_dirty;      /* parameters changed since the model was last prepared */
    int values_dirty;          /* time, inputs or states changed since outputs were computed */
    int prepared;              /* the model's parameters were validated and its physics prepared */
    int terminated_by_model;   /* the model ended (a fold limit); no further steps */
    double last_successful_time;
    int event_pending;         /* CS event mode: doStep stopped at an event that fmi3UpdateDiscreteStates handles */
} tmp_core;

typedef struct tmp_instance tmp_instance;

/* Where log messages go: the FMI 2 or FMI 3 glue turns them into its callback. */
typedef void (*tmp_log_sink)(const tmp_instance *instance, tmp_fmi_status status, const char *category,
                             const char *message);

/* The FMI 3 Co-Simulation master's intermediate-update callback, as the FMI 3 glue forwards it:
 * returns 1 if the master requests an early return (at *early_return_time, s). */
typedef int (*tmp_intermediate_sink)(const tmp_instance *instance, double time, int can_return_early,
                                     double *early_return_time);

/* What an FMI 3 Co-Simulation master declared at instantiation (all zero in FMI 2 and ME). */
typedef struct tmp_cs_options {
    int event_mode_used;       /* eventModeUsed: the master handles events in Event Mode */
    int early_return_allowed;  /* earlyReturnAllowed */
    tmp_intermediate_sink intermediate_update; /* NULL: no intermediate updates */
} tmp_cs_options;

struct tmp_instance {
    const tmp_model_info *model;
    char *name;
    int fmi_version;           /* 2 or 3 */
    int interface;             /* TMP_MODEL_EXCHANGE or TMP_CO_SIMULATION */
    tmp_log_sink sink;
    void *sink_context;        /* the glue's callbacks and environment */
    int logging_on;
    unsigned log_mask;         /* bit i: category i enabled (when logging_on) */
    tmp_cs_options cs;
    tmp_core core;
    unsigned char *data;       /* the model's data block, model->data_size bytes */
    unsigned *computed;        /* value references of the computed Reals, in table order (fmu_instance.c) */
    size_t n_computed;
    char scratch[1024];        /* message formatting */
};

/* ---- services of the glue for the models ---------------------------------------------------- */

/* Log a message (printf format) in a category; debug categories only if enabled, status
 * categories (warning, discard, error) always. */
void tmp_log(tmp_instance *inst, tmp_fmi_status status, int category, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
/* Is x a flag, 0 or 1 (a deserialized state's Booleans and switches)? */
int tmp_is_flag(int x);
/* Is logging on for a category (to skip formatting work)? */
int tmp_log_enabled(const tmp_instance *inst, int category);

/* Co-Simulation: call the master's intermediate-update callback at time t (s) inside doStep, with
 * the model's values at t readable; the model has put its state into the values struct. Returns
 * 1 if the master requested an early return (at *early_return_time), 0 otherwise or without a
 * callback. */
int tmp_intermediate_update(tmp_instance *inst, double t, int can_return_early, double *early_return_time);

/* ---- hooks each model implements ------------------------------------------------------------- */

/* The model's description (generated table plus data size). */
extern const tmp_model_info tmp_model;

/* After the start values were written into the values struct (instantiate, reset): initialise
 * the model's private part of the data block. */
void model_reset(tmp_instance *inst);

/* Validate the parameters and prepare the physics (calculated parameters, initial state).
 * Called at exitInitializationMode and, lazily, when values are read during initialisation.
 * Returns TMP_FMI_OK or TMP_FMI_ERROR after logging a message naming the parameter. */
tmp_fmi_status model_prepare(tmp_instance *inst);

/* Check an input value before it is stored (the value is finite; the model may check its
 * range). Returns TMP_FMI_OK, or a status after logging why the value was rejected. */
tmp_fmi_status model_check_input(tmp_instance *inst, unsigned vr, double value);

/* Compute outputs, derivatives and event indicators from time, inputs and states. */
tmp_fmi_status model_update(tmp_instance *inst);

/* Event update (Model Exchange, and Co-Simulation in event mode); sets *states_changed when the
 * continuous states changed and *again when another event iteration is needed. */
tmp_fmi_status model_event_update(tmp_instance *inst, int *states_changed, int *again);

/* Co-Simulation step from core.time to t_end; *t_reached is where the model stopped. The model
 * may stop early when inst->cs allows it: *early = 1 with *t_reached < t_end, and *event_pending = 1
 * when it stopped at an event whose update model_event_update applies (CS event mode). */
tmp_fmi_status model_do_step(tmp_instance *inst, double t_end, double *t_reached, int *early, int *event_pending);

/* Check the model data block of a deserialized FMU state before it is used (core: its
 * validated core part): every field in range (enumerations, sizes, finite doubles, invariants
 * such as y1 = 0 on the ground), derived constants equal to those of its parameters. Returns 1
 * if the block is one this build of the model could have made, else 0 with the reason, naming
 * the field, in why. Reads only. */
int model_check_data(const tmp_instance *inst, const tmp_core *core, const void *data, char *why, size_t why_size);

/* Partial derivative d(unknown)/d(known) at the current point (after model_update). Returns
 * TMP_FMI_OK, or TMP_FMI_ERROR for a pair that is not an unknown and a known of the model. */
tmp_fmi_status model_partial_derivative(tmp_instance *inst, unsigned unknown, unsigned known, double *value);

#endif /* FMU_MODEL_H */
