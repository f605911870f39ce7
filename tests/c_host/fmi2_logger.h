/*
 * fmi2_logger.h -- the FMI 2 logger callback of the C test hosts: every message above OK to stderr
 * as "[category] instance (status s): text".
 */
#ifndef FMI2_LOGGER_H
#define FMI2_LOGGER_H

#include <stdarg.h>
#include <stdio.h>

#include "fmi2Functions.h"

static void fmi2_stderr_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                               fmi2String category, fmi2String message, ...) {
    va_list args;
    (void)env;
    if (status == fmi2OK) return;
    fprintf(stderr, "[%s] %s (status %d): ", category, name, (int)status);
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

#endif /* FMI2_LOGGER_H */
