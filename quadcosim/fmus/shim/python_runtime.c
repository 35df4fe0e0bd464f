/* What the FMI 2.0 and the FMI 3.0 shim (shim.c, shim3.c) share, included by both before their other
 * headers: why pythonfmu's library could not be loaded (load_error, fail), and on Linux the Python
 * runtime loaded when the host has none, pythonfmu's library opened beside the shim
 * (open_pythonfmu), and the first instantiate run under the recorded environment
 * (python_before_start, python_after_start). pythonfmu 0.7.0 and pythonfmu3 share the library's
 * C++ (cppfmu, PySlaveInstance): what is said below of one holds for the other.
 */
#ifndef _WIN32
#define _GNU_SOURCE /* dladdr, dl_iterate_phdr, RTLD_DEFAULT */
#include <dlfcn.h>
#include <errno.h>
#include <link.h>
#include <pthread.h>
#include <sys/stat.h>
#endif

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char load_error[5000]; /* why pythonfmu's library could not be loaded; "" when it was */

/* Say why the library cannot be used (load_error); returns 0. */
static int fail(const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vsnprintf(load_error, sizeof load_error, format, args);
    va_end(args);
    return 0;
}

#ifndef _WIN32
int __cxa_atexit(void (*function)(void *), void *argument, void *dso_handle);

/* pythonfmu 0.7.0's library holds its interpreter state in a global std::shared_ptr and resets it
 * in an __attribute__((destructor)), finalizePythonInterpreter. The library is never unloaded
 * (its C++ symbols are STB_GNU_UNIQUE, so dlclose leaves it), and at the process's exit the
 * exit handlers destroy the shared_ptr first, then the destructor assigns to the destroyed one:
 * it decrements a count in freed memory, which now and then corrupts the heap ("corrupted
 * double-linked list", SIGABRT after the host's last line). Registered here, after the library
 * has registered its globals' destructors, finalizePythonInterpreter runs at exit before them,
 * so that both later steps find an empty pointer. Registered with no DSO, since this library
 * may be unloaded before the exit and pythonfmu's, where the function lives, is not; the call
 * through a one-argument type is how every atexit implementation calls void(void) functions. */
static void finalize_at_exit(void *handle)
{
    void (*finalize)(void) = (void (*)(void))dlsym(handle, "finalizePythonInterpreter");
    if (finalize != NULL)
        __cxa_atexit((void (*)(void *))finalize, NULL, NULL);
}

/* ------------------------------------------------------- the Python runtime, when the host has none */

/* pythonfmu's library calls Python's C API without linking libpython: in a host that is not Python
 * it would not load ("undefined symbol: _Py_NoneStruct"). This library then loads the Python the
 * FMU was built with, as the build recorded it in FMU_DIR/resources/shim_python.txt
 * (quadcosim/fmus/shim/python.py): libpython with its symbols global, checked to be that Python's
 * major.minor, after checking that its standard library and the slave's site-packages are there.
 * pythonfmu's library starts the interpreter in its first instantiate, which runs here with
 * PYTHONHOME the recorded home and the recorded folders first on PYTHONPATH; the host's own values
 * are back when it returns. A host with Python in its global scope (fmpy in a Python process, a
 * host under `quadcosim env`) has Py_IsInitialized there: then none of this happens. A libpython
 * the host has loaded without global symbols is used if it is the recorded file, and refused if
 * it is another: a process never gets a second libpython. */
#define RECORD "shim_python.txt"
#define FIX "rebuild the FMU on this machine with `quadcosim build`, or start the host under `quadcosim env`"
#define MAX_PATHS 64

static const char *const KEYS[] = {"version", "library", "home", "stdlib", "unavailable"};
enum { VERSION, LIBRARY, HOME, STDLIB, UNAVAILABLE, N_KEYS };

static struct {
    char record[4200];   /* FMU_DIR/resources/shim_python.txt */
    char text[16384];    /* its contents, each line cut at its '\n' */
    const char *value[N_KEYS];
    const char *paths[MAX_PATHS];
    size_t n_paths;
    int (*is_initialized)(void);
    int own;   /* this library loaded libpython */
    int start; /* the interpreter is still to start, under the recorded environment */
} python;

/* python.record from this library's path FMU_DIR/binaries/linux64/<model>.so; 0 when it has none. */
static int find_record(const char *self)
{
    char *slash;
    int k;
    if (strlen(self) + sizeof "/resources/" RECORD > sizeof python.record)
        return fail("this library's path is too long: %s", self);
    strcpy(python.record, self);
    for (k = 0; k < 3; k++) {
        if ((slash = strrchr(python.record, '/')) != NULL) {
            *slash = '\0';
        } else if (k == 2) {
            strcpy(python.record, ".");
        } else {
            return fail("%s is not in an FMU's binaries/<platform>/", self);
        }
    }
    strcat(python.record, "/resources/" RECORD);
    return 1;
}

/* Read and parse python.record: 0 (and load_error) when it does not name a usable Python. */
static int read_record(void)
{
    FILE *file = fopen(python.record, "r");
    char *line, *next, *value;
    size_t n;
    int number = 0, key;
    if (file == NULL) return fail("cannot read %s: %s; %s", python.record, strerror(errno), FIX);
    n = fread(python.text, 1, sizeof python.text - 1, file);
    fclose(file);
    if (n == sizeof python.text - 1) return fail("%s is longer than %lu bytes", python.record, (unsigned long)n);
    python.text[n] = '\0';
    for (line = python.text; *line != '\0'; line = next) {
        number++;
        next = line + strcspn(line, "\n");
        if (*next != '\0') *next++ = '\0';
        if (*line == '#' || *line == '\0') continue;
        if ((value = strchr(line, ' ')) == NULL) return fail("%s, line %d: no value", python.record, number);
        *value++ = '\0';
        if (strcmp(line, "path") == 0) {
            if (python.n_paths == MAX_PATHS) return fail("%s: more than %d paths", python.record, MAX_PATHS);
            python.paths[python.n_paths++] = value;
            continue;
        }
        for (key = 0; key < N_KEYS && strcmp(line, KEYS[key]) != 0; key++) continue;
        if (key == N_KEYS) return fail("%s, line %d: unknown entry '%s'", python.record, number, line);
        python.value[key] = value;
    }
    if (python.value[UNAVAILABLE] != NULL)
        return fail("no Python in this process, and the FMU's build recorded none: %s", python.value[UNAVAILABLE]);
    for (key = 0; key < UNAVAILABLE; key++) {
        if (python.value[key] == NULL) return fail("%s has no '%s' line; %s", python.record, KEYS[key], FIX);
    }
    return 1;
}

/* 1 when `path` exists; else 0, and load_error names it. */
static int present(const char *path)
{
    struct stat status;
    if (stat(path, &status) == 0) return 1;
    return fail("the Python this FMU was built with is gone: %s: %s (recorded in %s); %s", path, strerror(errno),
                python.record, FIX);
}

/* 1 when the folders of the recorded home (prefix[:exec_prefix]) exist: a PYTHONHOME that is not
   there would make the interpreter exit the host at its start. */
static int homes_present(void)
{
    char home[4200];
    const char *part = python.value[HOME];
    for (;;) {
        size_t n = strcspn(part, ":");
        snprintf(home, sizeof home, "%.*s", (int)n, part);
        if (!present(home)) return 0;
        if (part[n] == '\0') return 1;
        part += n + 1;
    }
}

/* dl_iterate_phdr's callback: the first libpython mapped into the process, into `found`
   (libpython3.so, the stable ABI's stub, is not one: it only links to one). */
static int mapped_libpython(struct dl_phdr_info *info, size_t size, void *found)
{
    const char *base = strrchr(info->dlpi_name, '/');
    (void)size;
    base = base != NULL ? base + 1 : info->dlpi_name;
    if (strncmp(base, "libpython", 9) != 0 || strcmp(base, "libpython3.so") == 0) return 0;
    snprintf(found, 4096, "%s", info->dlpi_name);
    return 1;
}

/* 1 when `a` and `b` are one file. */
static int same_file(const char *a, const char *b)
{
    struct stat x, y;
    return stat(a, &x) == 0 && stat(b, &y) == 0 && x.st_dev == y.st_dev && x.st_ino == y.st_ino;
}

/* When the process has no Python in its global scope: load the recorded one. 0 when it cannot. */
static int load_python(const char *self)
{
    char stdlib_landmark[4200], mapped[4096] = "";
    const char *(*get_version)(void), *version;
    size_t k, n;
    void *handle;
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") != NULL) return 1;
    if (!find_record(self) || !read_record()) return 0;
    snprintf(stdlib_landmark, sizeof stdlib_landmark, "%s/os.py", python.value[STDLIB]);
    if (!present(python.value[LIBRARY]) || !present(stdlib_landmark) || !homes_present()) return 0;
    for (k = 0; k < python.n_paths; k++) {
        if (!present(python.paths[k])) return 0;
    }
    dl_iterate_phdr(mapped_libpython, mapped);
    if (mapped[0] != '\0' && !same_file(mapped, python.value[LIBRARY]))
        return fail("this process has loaded another libpython, %s, not the FMU's %s (one Python per process)",
                    mapped, python.value[LIBRARY]);
    if ((handle = dlopen(python.value[LIBRARY], RTLD_NOW | RTLD_GLOBAL)) == NULL)
        return fail("cannot load the FMU's Python: %s; %s", dlerror(), FIX);
    get_version = (const char *(*)(void))dlsym(handle, "Py_GetVersion");
    python.is_initialized = (int (*)(void))dlsym(handle, "Py_IsInitialized");
    version = get_version != NULL ? get_version() : "";
    n = strlen(python.value[VERSION]);
    if (python.is_initialized == NULL || strncmp(version, python.value[VERSION], n) != 0 || version[n] != '.') {
        fail("the Python this FMU was built with has changed: %s is Python %.*s, the build's was %s; %s",
             python.value[LIBRARY], (int)strcspn(version, " "), version, python.value[VERSION], FIX);
        dlclose(handle); /* after the message: `version` lies in it */
        return 0;
    }
    python.own = 1;
    python.start = !python.is_initialized();
    return 1;
}

/* setenv(name, value), or unsetenv(name) when value is NULL. */
static void put_environment(const char *name, const char *value)
{
    if (value != NULL) setenv(name, value, 1);
    else unsetenv(name);
}

/* PYTHONHOME and PYTHONPATH for the interpreter: the recorded ones, the host's PYTHONPATH after
   them. The host's two values are saved in saved[0..1] (NULL: unset), malloc'ed. 0: no memory. */
static int set_python_environment(char *saved[2])
{
    const char *old[2] = {getenv("PYTHONHOME"), getenv("PYTHONPATH")};
    size_t k, size = old[1] != NULL ? strlen(old[1]) + 1 : 1;
    char *path;
    for (k = 0; k < python.n_paths; k++) size += strlen(python.paths[k]) + 1;
    for (k = 0; k < 2; k++) saved[k] = old[k] != NULL ? strdup(old[k]) : NULL;
    path = malloc(size);
    if (path == NULL || (old[0] != NULL && saved[0] == NULL) || (old[1] != NULL && saved[1] == NULL)) {
        free(path);
        free(saved[0]);
        free(saved[1]);
        return 0;
    }
    path[0] = '\0';
    for (k = 0; k < python.n_paths; k++) strcat(strcat(path, k > 0 ? ":" : ""), python.paths[k]);
    if (old[1] != NULL) strcat(strcat(path, python.n_paths > 0 ? ":" : ""), old[1]);
    setenv("PYTHONHOME", python.value[HOME], 1);
    setenv("PYTHONPATH", path, 1);
    free(path);
    return 1;
}

/* pythonfmu's library, `<this library's name>_pythonfmu.so` beside this one, loaded after the Python
 * runtime when the process has none; `self` an address in this library. NULL (and load_error)
 * when it cannot be. */
static void *open_pythonfmu(const void *self)
{
    char path[4096];
    Dl_info info;
    char *dot;
    void *handle;
    if (dladdr(self, &info) == 0 || info.dli_fname == NULL ||
        strlen(info.dli_fname) + sizeof "_pythonfmu.so" > sizeof path) {
        fail("cannot find this library's own path");
        return NULL;
    }
    if (!load_python(info.dli_fname)) return NULL;
    strcpy(path, info.dli_fname);
    dot = strrchr(path, '.');
    strcpy(dot != NULL && strchr(dot, '/') == NULL ? dot : path + strlen(path), "_pythonfmu.so");
    handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (handle == NULL) {
        fail("cannot load %s: %s", path, dlerror());
        return NULL;
    }
    finalize_at_exit(handle);
    return handle;
}

/* Around pythonfmu's instantiate: the first after this library loaded libpython starts the
   interpreter, under the recorded PYTHONHOME and PYTHONPATH; the host's come back after it. */
typedef struct {
    int starts;     /* this instantiate starts the interpreter */
    char *saved[2]; /* the host's PYTHONHOME and PYTHONPATH (NULL: unset) */
} Start;

static pthread_mutex_t starting = PTHREAD_MUTEX_INITIALIZER;

/* Before pythonfmu's instantiate; 0 when out of memory (then call nothing else). */
static int python_before_start(Start *start)
{
    start->starts = 0;
    if (!python.own) return 1;
    pthread_mutex_lock(&starting);
    if ((start->starts = python.start) && !set_python_environment(start->saved)) {
        pthread_mutex_unlock(&starting);
        return 0;
    }
    return 1;
}

/* After pythonfmu's instantiate, when python_before_start said 1. */
static void python_after_start(Start *start)
{
    if (!python.own) return;
    if (start->starts) {
        put_environment("PYTHONHOME", start->saved[0]);
        put_environment("PYTHONPATH", start->saved[1]);
        free(start->saved[0]);
        free(start->saved[1]);
        python.start = !python.is_initialized();
    }
    pthread_mutex_unlock(&starting);
}
#endif
