/* A minimal FMI 2.0 co-simulation master for a closed loop of several FMUs, in C, Jacobi like
 * libcosim: every FMU steps from t_k to t_k+1 with the inputs set from the others' outputs
 * at t_k, then all connections are applied. For tests/test_engines_fresh.py (the exported SSP
 * loop's FMUs run by a C program in a process of its own).
 *
 * usage: loop PLAN_FILE
 * The plan, one directive per line:
 *   fmu UNZIPDIR MODEL_IDENTIFIER GUID        (index = order of appearance, from 0)
 *   connect FROM_FMU FROM_VR TO_FMU TO_VR     (Real variables)
 *   record FMU VR                             (printed after initialization and each step)
 *   steps N H
 *   clean_exit                                (optional: see the end)
 * Initialization: each FMU is set up at t = 0 with its start values, enters and exits
 * initialization mode; then the connections are applied once (the controller decides t_0
 * from the plant's initial outputs). Output: N + 1 lines of the recorded values (%.17g).
 * It ends with _exit for PythonFMU's embedded interpreter (see master.c); with `clean_exit`
 * it terminates and frees every instance, unloads every binary and returns from main, as a
 * C master normally ends (what a native FMU must survive).
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

#define MAX_FMUS 8
#define MAX_LINKS 256

typedef struct {
    void *lib;
    fmi2Component c;
    fmi2GetRealTYPE *get;
    fmi2SetRealTYPE *set;
    fmi2DoStepTYPE *step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list args;
    (void)env;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", instance, (int)status, category);
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

static int load(Fmu *f, const char *dir, const char *id, const char *guid, int index) {
    char path[8192], resources[8192], name[32];
    static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(resources, sizeof resources, "file://%s/resources", dir);
    snprintf(name, sizeof name, "fmu%d", index);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "loop: dlopen %s failed: %s\n", path, dlerror());
        return -1;
    }
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)dlsym(lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)dlsym(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter =
        (fmi2EnterInitializationModeTYPE *)dlsym(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_init =
        (fmi2ExitInitializationModeTYPE *)dlsym(lib, "fmi2ExitInitializationMode");
    f->get = (fmi2GetRealTYPE *)dlsym(lib, "fmi2GetReal");
    f->set = (fmi2SetRealTYPE *)dlsym(lib, "fmi2SetReal");
    f->step = (fmi2DoStepTYPE *)dlsym(lib, "fmi2DoStep");
    f->terminate = (fmi2TerminateTYPE *)dlsym(lib, "fmi2Terminate");
    f->free_instance = (fmi2FreeInstanceTYPE *)dlsym(lib, "fmi2FreeInstance");
    f->lib = lib;
    if (!instantiate || !setup || !enter || !exit_init || !f->get || !f->set || !f->step ||
        !f->terminate || !f->free_instance) {
        fprintf(stderr, "loop: %s lacks an FMI 2.0 co-simulation function\n", path);
        return -1;
    }
    f->c = instantiate(name, fmi2CoSimulation, guid, resources, &callbacks, fmi2False, fmi2False);
    if (!f->c || setup(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning ||
        enter(f->c) > fmi2Warning || exit_init(f->c) > fmi2Warning) {
        fprintf(stderr, "loop: %s: instantiation or initialization failed\n", path);
        return -1;
    }
    return 0;
}

typedef struct {
    int from, to;
    fmi2ValueReference from_vr, to_vr;
} Link;

/* every connection's value read first, then all set: the outputs of one instant */
static int exchange(Fmu *fmus, const Link *links, int n) {
    static double values[MAX_LINKS];
    for (int i = 0; i < n; i++)
        if (fmus[links[i].from].get(fmus[links[i].from].c, &links[i].from_vr, 1, &values[i]) >
            fmi2Warning)
            return -1;
    for (int i = 0; i < n; i++)
        if (fmus[links[i].to].set(fmus[links[i].to].c, &links[i].to_vr, 1, &values[i]) >
            fmi2Warning)
            return -1;
    return 0;
}

static int record(Fmu *fmus, const Link *recs, int n) {
    for (int i = 0; i < n; i++) {
        double v;
        if (fmus[recs[i].from].get(fmus[recs[i].from].c, &recs[i].from_vr, 1, &v) > fmi2Warning)
            return -1;
        printf(i ? " %.17g" : "%.17g", v);
    }
    putchar('\n');
    return 0;
}

int main(int argc, char **argv) {
    Fmu fmus[MAX_FMUS];
    Link links[MAX_LINKS], recs[MAX_LINKS];
    int nf = 0, nl = 0, nr = 0, clean = 0;
    long steps = 0;
    double h = 0.0;
    char line[8192];
    if (argc != 2) {
        fprintf(stderr, "usage: loop PLAN_FILE\n");
        return 2;
    }
    FILE *plan = fopen(argv[1], "r");
    if (!plan) {
        perror(argv[1]);
        return 2;
    }
    while (fgets(line, sizeof line, plan)) {
        char dir[4096], id[512], guid[512];
        unsigned a, b, c, d;
        if (sscanf(line, "fmu %4095s %511s %511s", dir, id, guid) == 3) {
            if (nf == MAX_FMUS || load(&fmus[nf], dir, id, guid, nf) < 0) return 3;
            nf++;
        } else if (sscanf(line, "connect %u %u %u %u", &a, &b, &c, &d) == 4 && nl < MAX_LINKS) {
            links[nl++] = (Link){(int)a, (int)c, b, d};
        } else if (sscanf(line, "record %u %u", &a, &b) == 2 && nr < MAX_LINKS) {
            recs[nr++] = (Link){(int)a, 0, b, 0};
        } else if (strncmp(line, "clean_exit", 10) == 0) {
            clean = 1;
        } else if (sscanf(line, "steps %ld %lf", &steps, &h) != 2) {
            fprintf(stderr, "loop: cannot read plan line: %s", line);
            return 2;
        }
    }
    fclose(plan);
    for (int i = 0; i < nl; i++)
        if (links[i].from >= nf || links[i].to >= nf) return 2;
    if (exchange(fmus, links, nl) < 0 || record(fmus, recs, nr) < 0) return 4;
    for (long k = 0; k < steps; k++) {
        double t = (double)k * h;
        for (int i = 0; i < nf; i++)
            if (fmus[i].step(fmus[i].c, t, h, fmi2True) > fmi2Warning) {
                fprintf(stderr, "loop: FMU %d: doStep failed at t = %g\n", i, t);
                return 5;
            }
        if (exchange(fmus, links, nl) < 0 || record(fmus, recs, nr) < 0) return 6;
    }
    fflush(stdout);
    fflush(stderr);
    if (!clean) _exit(0);
    for (int i = 0; i < nf; i++) {
        if (fmus[i].terminate(fmus[i].c) > fmi2Warning) return 7;
        fmus[i].free_instance(fmus[i].c);
        if (dlclose(fmus[i].lib) != 0) return 8;
    }
    return 0;
}
