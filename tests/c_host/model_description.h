/* Reading what a test host needs from an unzipped FMU's modelDescription.xml (the token or GUID and
 * value references by name), FMI 2 and FMI 3, with no XML library: the one copy for every C host. */
#ifndef TMPJUMP_TEST_MODEL_DESCRIPTION_H
#define TMPJUMP_TEST_MODEL_DESCRIPTION_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The whole file as a NUL-terminated string (NULL if it cannot be read); the caller frees it. */
static char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    long n;
    char *text;
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    n = ftell(f);
    fseek(f, 0, SEEK_SET);
    text = (char *)malloc((size_t)n + 1);
    if (text && fread(text, 1, (size_t)n, f) != (size_t)n) {
        free(text);
        text = NULL;
    }
    if (text) text[n] = '\0';
    fclose(f);
    return text;
}

/* Copy the value of attribute `attr` of the tag that starts at (or contains) `from` into out. */
static int attribute(const char *from, const char *attr, char *out, size_t size) {
    char key[64];
    const char *p, *end, *close = from ? strchr(from, '>') : NULL;
    if (!from) return 0;
    snprintf(key, sizeof key, " %s=\"", attr);
    p = strstr(from, key);
    if (!p || (close && p > close)) return 0;
    p += strlen(key);
    end = strchr(p, '"');
    if (!end || (size_t)(end - p) >= size) return 0;
    memcpy(out, p, (size_t)(end - p));
    out[end - p] = '\0';
    return 1;
}

/* The value reference of the variable called `name` (FMI 2 ScalarVariable or FMI 3 element of any
 * type; fmi2ValueReference and fmi3ValueReference are both unsigned int). */
static int value_reference(const char *xml, const char *name, unsigned *vr) {
    char key[96], text[32];
    const char *p;
    snprintf(key, sizeof key, " name=\"%s\"", name);
    p = strstr(xml, key);
    while (p && p > xml && *p != '<') p--; /* back to the start of the tag */
    if (!p || !attribute(p, "valueReference", text, sizeof text)) return 0;
    *vr = (unsigned)strtoul(text, NULL, 10);
    return 1;
}

#endif
