/*
 * state_layout.c -- where the fields of a serialized FMU state are: prints "<field> <byte offset>"
 * for the fields tests/test_native_fmu_hardening.py edits, "var <name> <byte offset>" for every
 * variable of the model's table, "digest" (where the integrity digest starts) and "size", so that
 * the test crafts states the way an attacker with the sources would, without hard-coding a layout.
 *
 * Built from an FMU's own sources/ (the glue and the model are included: their structs are
 * private to them); TMPJumper by default, TMPSpringDamper with -DSPRING_DAMPER:
 *   gcc -std=c99 -I<sources> state_layout.c <sources>/tmp_physics.c <sources>/tmp_ode.c
 *       <sources>/tmp_simulate.c -lm
 */
#include <stdio.h>

#include "fmu_instance.c"
#ifdef SPRING_DAMPER
#include "model_springdamper.c"
#else
#include "model_jumper.c"
#endif

#define FIELD(name, offset) printf("%s %zu\n", name, (size_t)(offset))

int main(void) {
    const size_t core = sizeof(tmp_serial_header);
    const size_t data = core + sizeof(tmp_core);
    for (size_t i = 0; i < tmp_model.n_variables; i++)
        printf("var %s %zu\n", tmp_model.variables[i].name, data + tmp_model.variables[i].offset);
    FIELD("digest", data + tmp_model.data_size);
    FIELD("size", data + tmp_model.data_size + SERIAL_DIGEST_SIZE);
#ifndef SPRING_DAMPER
    FIELD("header.version", offsetof(tmp_serial_header, version));
    FIELD("header.identifier", offsetof(tmp_serial_header, identifier));
    FIELD("core.state", core + offsetof(tmp_core, state));
    FIELD("core.time", core + offsetof(tmp_core, time));
    FIELD("core.values_dirty", core + offsetof(tmp_core, values_dirty));
    FIELD("v.y1", data + offsetof(model_data, v.y1));
    FIELD("v.alpha", data + offsetof(model_data, v.alpha));
    FIELD("v.crease_law", data + offsetof(model_data, v.crease_law));
    FIELD("v.C", data + offsetof(model_data, v.C));
    FIELD("jumper.C", data + offsetof(model_data, jumper.C));
    FIELD("sim.ode.n", data + offsetof(model_data, sim.ode.n));
    FIELD("sim.ode.t", data + offsetof(model_data, sim.ode.t));
    FIELD("sim.ode.x1", data + offsetof(model_data, sim.ode.x[1]));
    FIELD("sim.ode.x2", data + offsetof(model_data, sim.ode.x[2]));
    FIELD("v.y2", data + offsetof(model_data, v.y2));
    FIELD("sim.ended", data + offsetof(model_data, sim.ended));
    FIELD("sim.which_limit", data + offsetof(model_data, sim.which_limit));
    FIELD("sim.ode.h", data + offsetof(model_data, sim.ode.h));
    FIELD("sim.ode.have_f", data + offsetof(model_data, sim.ode.have_f));
    FIELD("sim.ode.n_steps", data + offsetof(model_data, sim.ode.n_steps));
    FIELD("sim.disc.mode", data + offsetof(model_data, sim.disc.mode));
    FIELD("sim.disc.jumps", data + offsetof(model_data, sim.disc.jumps));
    FIELD("sim.max_steps", data + offsetof(model_data, sim.max_steps));
    FIELD("sim.ahead_valid", data + offsetof(model_data, sim.ahead_valid));
    FIELD("sim.ahead.n", data + offsetof(model_data, sim.ahead.n));
    FIELD("sim.ahead.t", data + offsetof(model_data, sim.ahead.t));
    FIELD("sim.ahead_x_out", data + offsetof(model_data, sim.ahead_x_out));
    FIELD("sim.ahead_z1", data + offsetof(model_data, sim.ahead_z1));
    FIELD("sim.disc.t_liftoff", data + offsetof(model_data, sim.disc.t_liftoff));
    FIELD("flights.launch_t_liftoff", data + offsetof(model_data, flights.launch_t_liftoff));
    FIELD("flights.best_airtime", data + offsetof(model_data, flights.best_airtime));
    FIELD("block.jumper", data + offsetof(model_data, jumper));
    FIELD("block.sim", data + offsetof(model_data, sim));
    FIELD("block.sim.ahead", data + offsetof(model_data, sim.ahead));
    FIELD("block.ode", data + offsetof(model_data, ode));
    FIELD("block.A", data + offsetof(model_data, A));
    FIELD("block.flights", data + offsetof(model_data, flights));
    FIELD("block.t_seen", data + offsetof(model_data, t_seen));
    FIELD("ode.max_steps", data + offsetof(model_data, ode.max_steps));
    FIELD("jacobian_valid", data + offsetof(model_data, jacobian_valid));
#endif
    return 0;
}
