/* The command line of both C hosts (host.c for FMI 2.0, host3.c for FMI 3.0), parsed alike:
 *
 *   FMU_DIR MODEL_IDENTIFIER GUID_OR_TOKEN STEPS STEP_SIZE [-s VR=VALUE]... [-o NAME=VR]...
 *
 * STEPS a whole number >= 0, STEP_SIZE [s] > 0; each -s a value reference and a real value set
 * before initialization, each -o a name printed in the header and the value reference printed.
 */
#ifndef QUADCOSIM_C_HOST_COMMAND_LINE_H
#define QUADCOSIM_C_HOST_COMMAND_LINE_H

#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_VARS 64

typedef struct {
    char dir[PATH_MAX]; /* FMU_DIR, made absolute */
    const char *model_identifier, *guid;
    long steps;
    double step_size; /* [s] */
    unsigned int set_vrs[MAX_VARS], out_vrs[MAX_VARS];
    double set_values[MAX_VARS];
    const char *out_names[MAX_VARS];
    size_t out_name_lengths[MAX_VARS], n_set, n_out;
} Command;

static int usage(const char *problem) {
    fprintf(stderr, "host: %s\nusage: host FMU_DIR MODEL_IDENTIFIER GUID STEPS STEP_SIZE "
                    "[-s VR=VALUE]... [-o NAME=VR]...\n", problem);
    return 2;
}

/* Parse "VR=VALUE", both numbers; 1 on success. */
static int parse_set(const char *arg, unsigned int *vr, double *value) {
    char *end;
    unsigned long number = strtoul(arg, &end, 10);
    if (end == arg || *end != '=') return 0;
    *vr = (unsigned int)number;
    *value = strtod(end + 1, &end);
    return end != arg && *end == '\0';
}

/* Parse "NAME=VR"; 1 on success. */
static int parse_out(const char *arg, const char **name, size_t *name_length, unsigned int *vr) {
    const char *equals = strrchr(arg, '=');
    char *end;
    if (equals == NULL || equals == arg) return 0;
    *name = arg;
    *name_length = (size_t)(equals - arg);
    *vr = (unsigned int)strtoul(equals + 1, &end, 10);
    return end != equals + 1 && *end == '\0';
}

/* Fill `command` from argv; 0 when done, else 2 (the exit status of a bad command line, said). */
static int parse_command(int argc, char **argv, Command *command) {
    char *end;
    int a;
    memset(command, 0, sizeof *command);
    if (argc < 6) return usage("too few arguments");
    command->model_identifier = argv[2];
    command->guid = argv[3];
    command->steps = strtol(argv[4], &end, 10);
    if (*end != '\0' || command->steps < 0) return usage("STEPS must be a whole number >= 0");
    command->step_size = strtod(argv[5], &end);
    if (*end != '\0' || !(command->step_size > 0.0)) return usage("STEP_SIZE must be a number > 0");
    for (a = 6; a < argc; a += 2) {
        size_t *n_set = &command->n_set, *n_out = &command->n_out;
        if (a + 1 >= argc) return usage("an option without its value");
        if (strcmp(argv[a], "-s") == 0 && *n_set < MAX_VARS) {
            if (!parse_set(argv[a + 1], &command->set_vrs[*n_set], &command->set_values[*n_set]))
                return usage("-s takes VR=VALUE (a number each)");
            ++*n_set;
        } else if (strcmp(argv[a], "-o") == 0 && *n_out < MAX_VARS) {
            if (!parse_out(argv[a + 1], &command->out_names[*n_out], &command->out_name_lengths[*n_out],
                           &command->out_vrs[*n_out]))
                return usage("-o takes NAME=VR");
            ++*n_out;
        } else {
            return usage("unknown option, or more than 64 of one kind");
        }
    }
    if (realpath(argv[1], command->dir) == NULL) return usage("FMU_DIR does not exist");
    return 0;
}

/* The CSV header: time, then the -o names. */
static void print_header(const Command *command) {
    size_t i;
    printf("time");
    for (i = 0; i < command->n_out; i++) printf(",%.*s", (int)command->out_name_lengths[i], command->out_names[i]);
    putchar('\n');
}

/* One CSV row: time [s] and n values, in %.17g. */
static void print_values(double time, const double *values, size_t n) {
    size_t i;
    printf("%.17g", time);
    for (i = 0; i < n; i++) printf(",%.17g", values[i]);
    putchar('\n');
}

/* Resolve one function by name in `library` (dlsym); NULL (and a message) when it lacks it. */
static void *resolve(void *library, const char *name) {
    void *symbol = dlsym(library, name);
    if (symbol == NULL) fprintf(stderr, "host: the FMU does not export %s\n", name);
    return symbol;
}

#endif
