/*
 * fmu_instance.h -- the FMI machinery written once for FMI 2 and FMI 3 (fmu_instance.c): the
 * state machine, get/set through the variable table, logging, FMU state snapshots, directional
 * derivatives. fmu_fmi2.c and fmu_fmi3.c are thin adapters from the FMI signatures to these
 * functions; every function takes the FMI function name for its messages.
 */
#ifndef FMU_INSTANCE_H
#define FMU_INSTANCE_H

#include <stddef.h>

#include "fmu_model.h"

/* Create an instance; NULL (after logging through sink) if the token does not match. */
tmp_instance *tmp_instance_new(const char *function, const char *name, int fmi_version, int interface,
                               const char *token, int logging_on, tmp_log_sink sink, void *sink_context);
void tmp_instance_free(tmp_instance *inst);

/* Is the call allowed in the current state (a mask of TMP_STATE_*) and interface (-1: both)?
 * If not, logs "illegal call sequence" and returns 0. */
int tmp_allowed(tmp_instance *inst, const char *function, int states, int interface);
const char *tmp_state_name(int state);

tmp_fmi_status tmp_set_debug_logging(tmp_instance *inst, const char *function, int on, size_t n,
                                     const char *const categories[]);
tmp_fmi_status tmp_setup_experiment(tmp_instance *inst, const char *function, int tolerance_defined,
                                    double tolerance, double start_time, int stop_time_defined, double stop_time);
tmp_fmi_status tmp_enter_initialization(tmp_instance *inst, const char *function);
tmp_fmi_status tmp_exit_initialization(tmp_instance *inst, const char *function);
tmp_fmi_status tmp_terminate(tmp_instance *inst, const char *function);
tmp_fmi_status tmp_reset(tmp_instance *inst, const char *function);

/* Values. Integers travel as long long so that FMI 2 Integer, FMI 3 Int32 and Int64 share one
 * path; `types` is a mask (1 << TMP_TYPE_*) of the variable types the FMI function may access. */
tmp_fmi_status tmp_get_reals(tmp_instance *inst, const char *function, const unsigned *vr, size_t n, double *v);
tmp_fmi_status tmp_set_reals(tmp_instance *inst, const char *function, const unsigned *vr, size_t n, const double *v);
tmp_fmi_status tmp_get_integers(tmp_instance *inst, const char *function, const unsigned *vr, size_t n,
                                long long *v, unsigned types);
tmp_fmi_status tmp_set_integers(tmp_instance *inst, const char *function, const unsigned *vr, size_t n,
                                const long long *v, unsigned types);
tmp_fmi_status tmp_get_booleans(tmp_instance *inst, const char *function, const unsigned *vr, size_t n, int *v);
tmp_fmi_status tmp_set_booleans(tmp_instance *inst, const char *function, const unsigned *vr, size_t n, const int *v);
/* A type the model has no variables of: OK for n == 0, else Error naming the first reference. */
tmp_fmi_status tmp_no_such_variables(tmp_instance *inst, const char *function, const unsigned *vr, size_t n);
/* An optional capability this FMU does not provide. */
tmp_fmi_status tmp_unsupported(tmp_instance *inst, const char *function, const char *why);

/* Model Exchange; enter_event_mode and update_discrete_states also in Co-Simulation event mode. */
tmp_fmi_status tmp_enter_event_mode(tmp_instance *inst, const char *function);
tmp_fmi_status tmp_update_discrete_states(tmp_instance *inst, const char *function, int *again, int *terminate,
                                          int *nominals_changed, int *values_changed, int *next_time_defined,
                                          double *next_time);
tmp_fmi_status tmp_enter_continuous_time_mode(tmp_instance *inst, const char *function);
tmp_fmi_status tmp_completed_integrator_step(tmp_instance *inst, const char *function, int *enter_event_mode,
                                             int *terminate);
tmp_fmi_status tmp_set_time(tmp_instance *inst, const char *function, double time);
tmp_fmi_status tmp_set_continuous_states(tmp_instance *inst, const char *function, const double *x, size_t n);
tmp_fmi_status tmp_get_continuous_states(tmp_instance *inst, const char *function, double *x, size_t n);
tmp_fmi_status tmp_get_derivatives(tmp_instance *inst, const char *function, double *dx, size_t n);
tmp_fmi_status tmp_get_event_indicators(tmp_instance *inst, const char *function, double *z, size_t n);
tmp_fmi_status tmp_get_nominals(tmp_instance *inst, const char *function, double *x, size_t n);

/* Co-Simulation. */
/* early_return, event_handling_needed (FMI 3; NULL in FMI 2): the step stopped before t + h, at an
 * event that needs Event Mode when event_handling_needed. */
tmp_fmi_status tmp_do_step(tmp_instance *inst, const char *function, double t, double h, double *last_time,
                           int *terminate, int *early_return, int *event_handling_needed);
/* Co-Simulation with eventModeUsed: Event Mode -> Step Mode. */
tmp_fmi_status tmp_enter_step_mode(tmp_instance *inst, const char *function);

/* Derivatives: sensitivity = J seed (directional), or seed^T J (adjoint), J = d unknowns / d knowns. */
tmp_fmi_status tmp_directional_derivative(tmp_instance *inst, const char *function, const unsigned *unknowns,
                                          size_t n_unknowns, const unsigned *knowns, size_t n_knowns,
                                          const double *seed, double *sensitivity);
tmp_fmi_status tmp_adjoint_derivative(tmp_instance *inst, const char *function, const unsigned *unknowns,
                                      size_t n_unknowns, const unsigned *knowns, size_t n_knowns,
                                      const double *seed, double *sensitivity);

/* FMU state: an opaque snapshot (core + model data block). */
tmp_fmi_status tmp_get_fmu_state(tmp_instance *inst, const char *function, void **state);
tmp_fmi_status tmp_set_fmu_state(tmp_instance *inst, const char *function, const void *state);
tmp_fmi_status tmp_free_fmu_state(tmp_instance *inst, const char *function, void **state);
tmp_fmi_status tmp_serialized_size(tmp_instance *inst, const char *function, const void *state, size_t *size);
tmp_fmi_status tmp_serialize(tmp_instance *inst, const char *function, const void *state, unsigned char *bytes,
                             size_t size);
tmp_fmi_status tmp_deserialize(tmp_instance *inst, const char *function, const unsigned char *bytes, size_t size,
                               void **state);

#endif /* FMU_INSTANCE_H */
