/* fmi2host: a small FMI 2.0 co-simulation host in C, for tests (tests/test_c_host.py).
 *
 * It is what a non-Python tool does with an FMU: unzip it, read modelDescription.xml, dlopen
 * binaries/linux64/<modelIdentifier>.so, resolve the fmi2 functions, instantiate with
 * file://<unzipped>/resources, set start values, step with a fixed communication step while
 * applying an input CSV, record the outputs into a CSV, and tear down. No Python anywhere.
 *
 *   fmi2host [options] FMU          (FMU: a .fmu file or an unzipped FMU folder)
 *   fmi2host --system PLAN --output-file CSV [options]    (several FMUs: "system mode" below)
 *
 * The options follow fmusim's (Reference-FMUs) where they overlap. The calling sequence and the
 * recording order are fmpy's simulateCS (fmpy 0.3.32), which wrote the cross-check references:
 *   fmi2SetupExperiment(tolerance?, start, stop) -> start values -> fmi2EnterInitializationMode
 *   -> inputs(t0) -> fmi2ExitInitializationMode -> record(t0) -> loop { inputs(t_n);
 *   fmi2DoStep(t_n, h); t_n+1 = start + (n+1) h; record(t_n+1) } -> fmi2Terminate
 * Outputs are read after fmi2DoStep and before the inputs of the new instant are set.
 * Inputs are interpolated as fmpy does (input_value below); outside the file the nearest row
 * is held; a step ends early at an input time event (rows with equal times).
 *
 * Unlike fmusim, every failure is reported on stderr with its cause (dlerror() at dlopen, the
 * fmi2 function and the status it returned), and the exit status says where it failed:
 *   0 ok | 1 usage, file or model description | 2 the shared library (dlopen, dlsym)
 *   3 fmi2Instantiate returned NULL | 4 an fmi2 call returned fmi2Error/fmi2Fatal
 *   5 fmi2DoStep returned fmi2Discard (the rows up to the last good time are written)
 *
 * --teardown selects how the host ends, for the diagnosis in docs/fmus.md ("C hosts"):
 *   full (default)  fmi2Terminate, fmi2FreeInstance, dlclose, return from main
 *   keep-library    fmi2Terminate, fmi2FreeInstance, no dlclose, return from main
 *   no-free         fmi2Terminate, neither fmi2FreeInstance nor dlclose, return from main
 *   quick-exit      fmi2Terminate, fmi2FreeInstance, dlclose, then _exit(): no atexit
 *                   handlers and no destructors of libraries still loaded
 * --finalize-python calls a pythonfmu FMU's exported finalizePythonInterpreter() after the last
 * fmi2FreeInstance (the host-side workaround for the abort at exit); --instances N runs
 * instantiate ... free N times in turn in one process.
 *
 * Build: tests/hosts/build.sh (make c-host) -> build/hosts/fmi2host. Needs libxml2 and minizip.
 *
 * Windows (_WIN32; tests/test_native_win64.py cross-compiles it with `zig cc -target
 * x86_64-windows-gnu` and runs it under wine): LoadLibrary binaries/win64/<id>.dll, a file:///C:/
 * URI, and, as there is no libxml2 or minizip there, a small reader of modelDescription.xml
 * (elements and attributes: all this host reads) and no unzip: pass an unzipped FMU folder.
 */
#ifndef _WIN32
#define _GNU_SOURCE
#endif
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#ifdef _WIN32
#define FMI2HOST_NO_ZIP 1
#define FMI2HOST_MINI_XML 1
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
#define RTLD_NOW 0
#define RTLD_GLOBAL 0
#define RTLD_LOCAL 0
#define PLATFORM_BINARIES "binaries/win64/%s.dll"
#define strtok_r strtok_s
#define realpath(path, resolved) _fullpath((resolved), (path), PATH_MAX)
static char dl_message[512];
static void *dlopen(const char *path, int flags) { (void)flags; return LoadLibraryA(path); }
static void *dlsym(void *lib, const char *name) { return (void *)GetProcAddress((HMODULE)lib, name); }
static int dlclose(void *lib) { return FreeLibrary((HMODULE)lib) ? 0 : -1; }
static const char *dlerror(void) {
    DWORD code = GetLastError();
    int n = snprintf(dl_message, sizeof dl_message, "Windows error %lu: ", (unsigned long)code);
    FormatMessageA(FORMAT_MESSAGE_FROM_SYSTEM | FORMAT_MESSAGE_IGNORE_INSERTS, NULL, code, 0,
                   dl_message + n, (DWORD)(sizeof dl_message - (size_t)n), NULL);
    return dl_message;
}
#else
#include <dlfcn.h>
#include <ftw.h>
#include <unistd.h>
#define PLATFORM_BINARIES "binaries/linux64/%s.so"
#endif

#ifdef FMI2HOST_MINI_XML
/* The few libxml2 calls read_model makes, over a small DOM: elements with attributes, no text.
 * Enough for a modelDescription.xml (UTF-8, prolog, comments); entities of attribute values are
 * decoded (the five predefined and &#...;). */
#define XML_ELEMENT_NODE 1
#define XML_PARSE_NONET 0
typedef unsigned char xmlChar;
typedef struct xmlNode {
    int type;
    const xmlChar *name;
    char **attrs; /* name, value, ..., NULL */
    struct xmlNode *children, *next;
} xmlNode;
typedef struct { xmlNode *root; } xmlDoc;

static char *mini_decode(const char *s, size_t n) {
    char *out = malloc(n + 1), *o = out;
    if (!out) return NULL;
    for (size_t i = 0; i < n; i++) {
        if (s[i] != '&') { *o++ = s[i]; continue; }
        const char *semi = memchr(s + i, ';', n - i);
        if (!semi) { *o++ = s[i]; continue; }
        size_t len = (size_t)(semi - (s + i)) + 1;
        static const char *names[] = {"&lt;", "&gt;", "&amp;", "&quot;", "&apos;"};
        static const char chars[] = "<>&\"'";
        int done = 0;
        for (int k = 0; k < 5 && !done; k++)
            if (len == strlen(names[k]) && !strncmp(s + i, names[k], len)) { *o++ = chars[k]; done = 1; }
        if (!done && s[i + 1] == '#') {
            unsigned long c = s[i + 2] == 'x' ? strtoul(s + i + 3, NULL, 16) : strtoul(s + i + 2, NULL, 10);
            if (c < 0x80) *o++ = (char)c;  /* UTF-8 encode */
            else if (c < 0x800) { *o++ = (char)(0xC0 | c >> 6); *o++ = (char)(0x80 | (c & 63)); }
            else if (c < 0x10000) { *o++ = (char)(0xE0 | c >> 12); *o++ = (char)(0x80 | (c >> 6 & 63));
                                    *o++ = (char)(0x80 | (c & 63)); }
            else { *o++ = (char)(0xF0 | c >> 18); *o++ = (char)(0x80 | (c >> 12 & 63));
                   *o++ = (char)(0x80 | (c >> 6 & 63)); *o++ = (char)(0x80 | (c & 63)); }
            done = 1;
        }
        if (!done) { *o++ = s[i]; continue; }
        i += len - 1;
    }
    *o = '\0';
    return out;
}

/* parse the elements from *p up to the parent's end tag; NULL-terminated sibling list */
static xmlNode *mini_parse(const char **p, const char *end, int *error) {
    xmlNode *first = NULL, **link = &first;
    while (*p < end && !*error) {
        const char *lt = memchr(*p, '<', (size_t)(end - *p));
        if (!lt) { *p = end; break; }
        *p = lt;
        if (!strncmp(lt, "<!--", 4)) {
            const char *c = strstr(lt + 4, "-->");
            if (!c) { *error = 1; break; }
            *p = c + 3;
            continue;
        }
        if (lt[1] == '?' || lt[1] == '!') {
            const char *c = memchr(lt, '>', (size_t)(end - lt));
            if (!c) { *error = 1; break; }
            *p = c + 1;
            continue;
        }
        if (lt[1] == '/') { /* the parent's end tag */
            const char *c = memchr(lt, '>', (size_t)(end - lt));
            if (!c) *error = 1;
            *p = c ? c + 1 : end;
            break;
        }
        const char *q = lt + 1;
        while (q < end && !strchr(" \t\r\n/>", *q)) q++;
        xmlNode *node = calloc(1, sizeof *node);
        if (!node) { *error = 1; break; }
        node->type = XML_ELEMENT_NODE;
        node->name = (const xmlChar *)mini_decode(lt + 1, (size_t)(q - lt - 1));
        size_t nattrs = 0;
        node->attrs = calloc(1, sizeof(char *));
        int empty = 0;
        for (;;) {
            while (q < end && strchr(" \t\r\n", *q)) q++;
            if (q >= end) { *error = 1; break; }
            if (*q == '/' && q + 1 < end && q[1] == '>') { empty = 1; q += 2; break; }
            if (*q == '>') { q++; break; }
            const char *an = q;
            while (q < end && !strchr(" \t\r\n=", *q)) q++;
            const char *an_end = q;
            while (q < end && strchr(" \t\r\n", *q)) q++;
            if (q >= end || *q != '=') { *error = 1; break; }
            q++;
            while (q < end && strchr(" \t\r\n", *q)) q++;
            if (q >= end || (*q != '"' && *q != '\'')) { *error = 1; break; }
            char quote = *q++;
            const char *av = q;
            while (q < end && *q != quote) q++;
            if (q >= end) { *error = 1; break; }
            node->attrs = realloc(node->attrs, (2 * nattrs + 3) * sizeof(char *));
            node->attrs[2 * nattrs] = mini_decode(an, (size_t)(an_end - an));
            node->attrs[2 * nattrs + 1] = mini_decode(av, (size_t)(q - av));
            node->attrs[2 * ++nattrs] = NULL;
            q++;
        }
        *p = q;
        if (!empty && !*error) node->children = mini_parse(p, end, error);
        *link = node;
        link = &node->next;
    }
    return first;
}

static void mini_free(xmlNode *n) {
    while (n) {
        xmlNode *next = n->next;
        mini_free(n->children);
        for (char **a = n->attrs; a && *a; a++) free(*a);
        free(n->attrs);
        free((void *)n->name);
        free(n);
        n = next;
    }
}

static xmlDoc *xmlReadFile(const char *path, const char *encoding, int options) {
    (void)encoding; (void)options;
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *text = malloc((size_t)size + 1);
    if (!text || fread(text, 1, (size_t)size, f) != (size_t)size) { fclose(f); free(text); return NULL; }
    fclose(f);
    text[size] = '\0';
    const char *p = text;
    int error = 0;
    xmlNode *root = mini_parse(&p, text + size, &error);
    free(text);
    if (error || !root) { mini_free(root); return NULL; }
    xmlDoc *doc = calloc(1, sizeof *doc);
    doc->root = root;
    return doc;
}
static xmlNode *xmlDocGetRootElement(xmlDoc *doc) { return doc->root; }
static xmlChar *xmlGetProp(xmlNode *n, const xmlChar *name) {
    for (char **a = n->attrs; a && *a; a += 2)
        if (!strcmp(a[0], (const char *)name)) return (xmlChar *)a[1];
    return NULL;
}
static void xmlFree(void *p) { (void)p; } /* values belong to the node */
static void xmlFreeDoc(xmlDoc *doc) { mini_free(doc->root); free(doc); }
#else
#include <libxml/parser.h>
#include <libxml/tree.h>
#endif
#ifndef FMI2HOST_NO_ZIP
#include <unzip.h>
#endif

/* ---- the FMI 2.0 C API, as far as this host uses it (types as the standard defines them) */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime,
               fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef struct {
    fmi2Component (*Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                 const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    void (*FreeInstance)(fmi2Component);
    fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                                  fmi2Real);
    fmi2Status (*EnterInitializationMode)(fmi2Component);
    fmi2Status (*ExitInitializationMode)(fmi2Component);
    fmi2Status (*Terminate)(fmi2Component);
    fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
    fmi2Status (*GetInteger)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Integer *);
    fmi2Status (*GetBoolean)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Boolean *);
    fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
    fmi2Status (*SetInteger)(fmi2Component, const fmi2ValueReference *, size_t,
                             const fmi2Integer *);
    fmi2Status (*SetBoolean)(fmi2Component, const fmi2ValueReference *, size_t,
                             const fmi2Boolean *);
    fmi2Status (*SetString)(fmi2Component, const fmi2ValueReference *, size_t,
                            const fmi2String *);
    fmi2Status (*GetString)(fmi2Component, const fmi2ValueReference *, size_t, fmi2String *);
    fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
    fmi2Status (*GetRealStatus)(fmi2Component, fmi2StatusKind, fmi2Real *);
    fmi2Status (*GetBooleanStatus)(fmi2Component, fmi2StatusKind, fmi2Boolean *);
} Fmi2Api;

/* ---- model description -------------------------------------------------------------- */
typedef enum { T_REAL, T_INTEGER, T_BOOLEAN, T_STRING, T_ENUM } VarType;
typedef struct {
    char *name;
    fmi2ValueReference vr;
    VarType type;
    int is_output, is_input;
} Variable;

typedef struct {
    char *identifier, *guid;
    double start, stop, step;
    int has_start, has_stop, has_step;
    Variable *vars;
    size_t nvars;
} Model;

static char extracted_dir[PATH_MAX]; /* removed at exit, if the host unzipped the FMU */
static void remove_extracted(void);

static const char *STATUS[] = {"OK", "Warning", "Discard", "Error", "Fatal", "Pending"};
static const char *status_name(int s) { return s >= 0 && s <= 5 ? STATUS[s] : "?"; }

static void die(int code, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "fmi2host: ");
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    remove_extracted();
    exit(code);
}

static char *xstrdup(const char *s) {
    char *d = strdup(s ? s : "");
    if (!d) die(1, "out of memory");
    return d;
}

/* The whole of ``text`` as a finite double, or exit 1 naming ``what`` (no "abc" read as 0, no
 * trailing garbage, no NaN or infinity). */
static double strict_real(const char *text, const char *what) {
    char *end = NULL;
    errno = 0;
    double x = text ? strtod(text, &end) : NAN;
    if (!text || end == text || *end || errno == ERANGE || !isfinite(x))
        die(1, "%s = %s: not a finite number", what, text ? text : "(missing)");
    return x;
}

/* The whole of ``text`` as an integer that fits fmi2Integer, or exit 1 naming ``what``. */
static long strict_integer(const char *text, const char *what) {
    char *end = NULL;
    errno = 0;
    long x = text ? strtol(text, &end, 10) : 0;
    if (!text || end == text || *end || errno == ERANGE || x < INT_MIN || x > INT_MAX)
        die(1, "%s = %s: not an integer", what, text ? text : "(missing)");
    return x;
}

/* "true"/"1" or "false"/"0", or exit 1 naming ``what`` (no "yes" read as false). */
static int strict_boolean(const char *text, const char *what) {
    if (text && (!strcmp(text, "true") || !strcmp(text, "1"))) return 1;
    if (text && (!strcmp(text, "false") || !strcmp(text, "0"))) return 0;
    die(1, "%s = %s: not a Boolean (true, false, 1 or 0)", what, text ? text : "(missing)");
    return 0;
}

static char *attr(xmlNode *n, const char *name) {
    xmlChar *v = xmlGetProp(n, (const xmlChar *)name);
    char *s = v ? xstrdup((const char *)v) : NULL;
    xmlFree(v);
    return s;
}

static int attr_double(xmlNode *n, const char *name, double *out) {
    char *s = attr(n, name);
    if (!s) return 0;
    *out = strtod(s, NULL);
    free(s);
    return 1;
}

static void read_model(const char *dir, Model *m) {
    char path[PATH_MAX + 32];
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    xmlDoc *doc = xmlReadFile(path, NULL, XML_PARSE_NONET);
    if (!doc) die(1, "cannot read %s", path);
    xmlNode *root = xmlDocGetRootElement(doc);
    char *version = attr(root, "fmiVersion");
    if (!version || strcmp(version, "2.0") != 0)
        die(1, "%s: fmiVersion %s, this host runs FMI 2.0 only", path, version ? version : "?");
    free(version);
    m->guid = attr(root, "guid");
    size_t cap = 0;
    for (xmlNode *n = root->children; n; n = n->next) {
        if (n->type != XML_ELEMENT_NODE) continue;
        const char *tag = (const char *)n->name;
        if (!strcmp(tag, "CoSimulation")) {
            m->identifier = attr(n, "modelIdentifier");
        } else if (!strcmp(tag, "DefaultExperiment")) {
            m->has_start = attr_double(n, "startTime", &m->start);
            m->has_stop = attr_double(n, "stopTime", &m->stop);
            m->has_step = attr_double(n, "stepSize", &m->step);
        } else if (!strcmp(tag, "ModelVariables")) {
            for (xmlNode *v = n->children; v; v = v->next) {
                if (v->type != XML_ELEMENT_NODE || strcmp((const char *)v->name, "ScalarVariable"))
                    continue;
                if (m->nvars == cap) {
                    cap = cap ? 2 * cap : 64;
                    m->vars = realloc(m->vars, cap * sizeof *m->vars);
                    if (!m->vars) die(1, "out of memory");
                }
                Variable *var = &m->vars[m->nvars++];
                memset(var, 0, sizeof *var);
                var->name = attr(v, "name");
                char *vr = attr(v, "valueReference"), *causality = attr(v, "causality");
                var->vr = vr ? (fmi2ValueReference)strtoul(vr, NULL, 10) : 0;
                var->is_output = causality && !strcmp(causality, "output");
                var->is_input = causality && !strcmp(causality, "input");
                free(vr);
                free(causality);
                var->type = T_REAL;
                for (xmlNode *t = v->children; t; t = t->next) {
                    if (t->type != XML_ELEMENT_NODE) continue;
                    const char *k = (const char *)t->name;
                    var->type = !strcmp(k, "Integer") ? T_INTEGER : !strcmp(k, "Boolean") ? T_BOOLEAN
                              : !strcmp(k, "String") ? T_STRING : !strcmp(k, "Enumeration") ? T_ENUM
                              : T_REAL;
                    break;
                }
            }
        }
    }
    xmlFreeDoc(doc);
    if (!m->identifier) die(1, "%s: no <CoSimulation modelIdentifier=...>: not a co-simulation FMU",
                            path);
}

static Variable *find_var(Model *m, const char *name) {
    for (size_t i = 0; i < m->nvars; i++)
        if (!strcmp(m->vars[i].name, name)) return &m->vars[i];
    return NULL;
}

/* ---- unzip -------------------------------------------------------------------------- */
#ifdef FMI2HOST_NO_ZIP
static void remove_extracted(void) { extracted_dir[0] = '\0'; }
#else
static void mkdirs(char *path) { /* mkdir -p of the folders in path (up to the last '/') */
    for (char *p = path + 1; *p; p++) {
        if (*p != '/') continue;
        *p = '\0';
        if (mkdir(path, 0755) != 0 && errno != EEXIST) die(1, "mkdir %s: %s", path, strerror(errno));
        *p = '/';
    }
}

static void unzip_fmu(const char *fmu, const char *dest) {
    unzFile z = unzOpen64(fmu);
    if (!z) die(1, "%s: not a zip file (an FMU is a zip archive)", fmu);
    char name[PATH_MAX], path[2 * PATH_MAX], buf[65536];
    for (int rc = unzGoToFirstFile(z); rc == UNZ_OK; rc = unzGoToNextFile(z)) {
        unz_file_info64 info;
        if (unzGetCurrentFileInfo64(z, &info, name, sizeof name, NULL, 0, NULL, 0) != UNZ_OK)
            die(1, "%s: unreadable zip entry", fmu);
        if (strstr(name, "..")) die(1, "%s: entry %s leaves the archive", fmu, name);
        snprintf(path, sizeof path, "%s/%s", dest, name);
        mkdirs(path);
        size_t len = strlen(name);
        if (len && name[len - 1] == '/') continue;
        if (unzOpenCurrentFile(z) != UNZ_OK) die(1, "%s: cannot open entry %s", fmu, name);
        FILE *out = fopen(path, "wb");
        if (!out) die(1, "%s: %s", path, strerror(errno));
        int n;
        while ((n = unzReadCurrentFile(z, buf, sizeof buf)) > 0) fwrite(buf, 1, (size_t)n, out);
        if (n < 0) die(1, "%s: corrupt entry %s", fmu, name);
        fclose(out);
        unzCloseCurrentFile(z);
    }
    unzClose(z);
}

static int remove_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw) {
    (void)st; (void)flag; (void)ftw;
    return remove(path);
}

static void remove_extracted(void) {
    if (extracted_dir[0]) nftw(extracted_dir, remove_entry, 16, FTW_DEPTH | FTW_PHYS);
    extracted_dir[0] = '\0';
}
#endif

/* ---- CSV input ---------------------------------------------------------------------- */
typedef struct {
    size_t ncols, nrows;
    Variable **cols; /* column j + 1 (column 0 is time) */
    double *data;    /* nrows x (ncols + 1) */
    size_t cursor;   /* row of the last look-up (time only moves forward) */
} Input;

static char *unquote(char *s) {
    while (*s == ' ' || *s == '\t') s++;
    size_t n = strlen(s);
    while (n && (s[n - 1] == '\n' || s[n - 1] == '\r' || s[n - 1] == ' ')) s[--n] = '\0';
    if (n >= 2 && s[0] == '"' && s[n - 1] == '"') { s[n - 1] = '\0'; s++; }
    return s;
}

static void read_input(const char *file, Model *m, Input *in) {
    FILE *f = fopen(file, "r");
    if (!f) die(1, "%s: %s", file, strerror(errno));
    size_t cap = 1 << 16;
    char *line = malloc(cap);
    if (!line || !fgets(line, (int)cap, f)) die(1, "%s: empty input file", file);
    char *save, *tok = strtok_r(line, ",", &save);
    if (!tok || strcmp(unquote(tok), "time")) die(1, "%s: the first column must be time", file);
    while ((tok = strtok_r(NULL, ",", &save))) {
        char *name = unquote(tok);
        Variable *v = find_var(m, name);
        if (!v) die(1, "%s: %s is not a variable of %s", file, name, m->identifier);
        if (!v->is_input) die(1, "%s: %s is not an input of %s", file, name, m->identifier);
        if (v->type == T_STRING) die(1, "%s: String input %s is not supported", file, name);
        in->cols = realloc(in->cols, (in->ncols + 1) * sizeof *in->cols);
        in->cols[in->ncols++] = v;
    }
    size_t width = in->ncols + 1, rows_cap = 0;
    while (fgets(line, (int)cap, f)) {
        if (strspn(line, " \r\n") == strlen(line)) continue;
        if (in->nrows == rows_cap) {
            rows_cap = rows_cap ? 2 * rows_cap : 1024;
            in->data = realloc(in->data, rows_cap * width * sizeof(double));
            if (!in->data) die(1, "out of memory");
        }
        double *row = in->data + in->nrows * width;
        char *p = line;
        for (size_t j = 0; j < width; j++) {
            char *end;
            row[j] = strtod(p, &end);
            if (end == p) die(1, "%s: row %zu, column %zu is not a number", file, in->nrows + 2, j + 1);
            p = end;
            while (*p == ' ' || *p == '"') p++;
            if (j + 1 < width) {
                if (*p != ',') die(1, "%s: row %zu has %zu columns, expected %zu", file,
                                   in->nrows + 2, j + 1, width);
                p++;
            }
        }
        in->nrows++;
    }
    free(line);
    fclose(f);
    if (!in->nrows) die(1, "%s: no rows", file);
}

static int isclose(double a, double b) { /* Python's math.isclose, rel_tol = 1e-9 */
    return a == b || fabs(a - b) <= 1e-9 * fmax(fabs(a), fabs(b));
}

/* Value of column j at time t, computed as fmpy's Input.interpolate does (so that a result
 * can equal fmpy's to the bit): i0 = first row with time >= t; before the first row or after
 * the last, hold it; at a time event (several rows at t), the first row of the event, or with
 * after_event the last; otherwise w0 = (t1 - t) / (t1 - t0), v = w0 v0 + (1 - w0) v1. */
static double input_value(Input *in, size_t j, double t, int after_event) {
    size_t w = in->ncols + 1, n = in->nrows, i0 = in->cursor;
    const double *d = in->data;
    if (n < 2) return d[j + 1];
    if (i0 > 0 && d[(i0 - 1) * w] >= t) i0 = 0;
    while (i0 < n && d[i0 * w] < t) i0++;
    in->cursor = i0 > 0 ? i0 - 1 : 0;
    if (i0 == 0) return d[j + 1];
    if (i0 == n) return d[(n - 1) * w + j + 1];
    if (isclose(t, d[i0 * w]) && i0 < n - 1 && isclose(d[i0 * w], d[(i0 + 1) * w])) {
        if (after_event)
            while (i0 < n - 1 && isclose(d[i0 * w], d[(i0 + 1) * w])) i0++;
        return d[i0 * w + j + 1];
    }
    size_t i = i0 - 1;
    double t0 = d[i * w], t1 = d[(i + 1) * w];
    double w0 = (t1 - t) / (t1 - t0), w1 = 1 - w0;
    return w0 * d[i * w + j + 1] + w1 * d[(i + 1) * w + j + 1];
}

/* the first input time event after t (rows with equal times), or +inf */
static double next_event(const Input *in, double t) {
    size_t w = in->ncols + 1;
    for (size_t i = 0; i + 1 < in->nrows; i++) {
        double ti = in->data[i * w];
        if (isclose(ti, in->data[(i + 1) * w]) && ti > t && !isclose(ti, t)) return ti;
    }
    return INFINITY;
}

/* ---- the simulation ----------------------------------------------------------------- */
static Fmi2Api api;
static fmi2Component comp;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    char text[8192];
    va_list ap;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message ? message : "", ap);
    va_end(ap);
    fprintf(stderr, "[%s] %s%s%s: %s\n", status_name(status), instance ? instance : "",
            category ? " " : "", category ? category : "", text);
}

/* A status worse than fmi2Warning: reported (naming the instance `who` if given); fmi2Error
 * and fmi2Fatal end the host with exit status 4, and so does any other (fmi2Discard,
 * fmi2Pending) if `strict`, as our master does (cosim.fmu: every status > fmi2Warning fails). */
static void check_call(const Fmi2Api *a, fmi2Component c, const char *who, int strict,
                       fmi2Status s, const char *call) {
    if (s == fmi2OK || s == fmi2Warning) return;
    fprintf(stderr, "fmi2host: %s%s%s returned fmi2%s\n", who ? who : "", who ? ": " : "", call,
            status_name(s));
    if (s == fmi2Error || s == fmi2Fatal || strict) {
        if (s != fmi2Fatal) a->FreeInstance(c); /* after fmi2Fatal only exit is allowed */
        remove_extracted();
        exit(4);
    }
}

static void check(fmi2Status s, const char *call) { check_call(&api, comp, NULL, 0, s, call); }

static void *sym(void *lib, const char *name, int required) {
    void *f = dlsym(lib, name);
    if (!f && required) die(2, "dlsym(%s): %s", name, dlerror());
    return f;
}

/* Set v from its text form with the setter of its declared type (a Boolean is "true" or "1") */
static void set_value_in(const Fmi2Api *a, fmi2Component c, const char *who, int strict,
                         Variable *v, const char *text) {
    fmi2ValueReference vr = v->vr;
    char what[512];
    snprintf(what, sizeof what, "%s%s%s", who ? who : "", who ? "." : "", v->name);
    if (v->type == T_REAL) {
        fmi2Real x = strict_real(text, what);
        check_call(a, c, who, strict, a->SetReal(c, &vr, 1, &x), "fmi2SetReal");
    } else if (v->type == T_INTEGER || v->type == T_ENUM) {
        fmi2Integer x = (fmi2Integer)strict_integer(text, what);
        check_call(a, c, who, strict, a->SetInteger(c, &vr, 1, &x), "fmi2SetInteger");
    } else if (v->type == T_BOOLEAN) {
        fmi2Boolean x = strict_boolean(text, what);
        check_call(a, c, who, strict, a->SetBoolean(c, &vr, 1, &x), "fmi2SetBoolean");
    } else {
        fmi2String x = text;
        check_call(a, c, who, strict, a->SetString(c, &vr, 1, &x), "fmi2SetString");
    }
}

static void set_value(Variable *v, const char *text) { set_value_in(&api, comp, NULL, 0, v, text); }

static void apply_input(Input *in, double t, int after_event) {
    for (size_t j = 0; j < in->ncols; j++) {
        Variable *v = in->cols[j];
        double x = input_value(in, j, t, after_event);
        fmi2ValueReference vr = v->vr;
        if (v->type == T_REAL) {
            check(api.SetReal(comp, &vr, 1, &x), "fmi2SetReal");
        } else if (v->type == T_BOOLEAN) {
            fmi2Boolean b = x != 0;
            check(api.SetBoolean(comp, &vr, 1, &b), "fmi2SetBoolean");
        } else {
            fmi2Integer i = (fmi2Integer)lround(x);
            check(api.SetInteger(comp, &vr, 1, &i), "fmi2SetInteger");
        }
    }
}

static void record(FILE *out, Variable **vars, size_t n, double t) {
    if (!out) return;
    fprintf(out, "%.17g", t);
    for (size_t i = 0; i < n; i++) {
        fmi2ValueReference vr = vars[i]->vr;
        if (vars[i]->type == T_REAL) {
            fmi2Real x;
            check(api.GetReal(comp, &vr, 1, &x), "fmi2GetReal");
            fprintf(out, ",%.17g", x);
        } else if (vars[i]->type == T_BOOLEAN) {
            fmi2Boolean x;
            check(api.GetBoolean(comp, &vr, 1, &x), "fmi2GetBoolean");
            fprintf(out, ",%d", x ? 1 : 0);
        } else {
            fmi2Integer x;
            check(api.GetInteger(comp, &vr, 1, &x), "fmi2GetInteger");
            fprintf(out, ",%d", x);
        }
    }
    fputc('\n', out);
}

/* dlopen <dir>/binaries/linux64/<identifier>.so (win64/<identifier>.dll on Windows; the path
 * into lib_path, PATH_MAX + 64) and resolve the fmi2 functions into *a (exit 2 naming dlerror()
 * if one is missing) */
static void *load_library(const char *dir, const char *identifier, int global, Fmi2Api *a,
                          char *lib_path) {
    snprintf(lib_path, PATH_MAX + 64, "%s/", dir);
    size_t used = strlen(lib_path);
    snprintf(lib_path + used, PATH_MAX + 64 - used, PLATFORM_BINARIES, identifier);
    void *lib = dlopen(lib_path, RTLD_NOW | (global ? RTLD_GLOBAL : RTLD_LOCAL));
    if (!lib) die(2, "cannot load %s: %s", lib_path, dlerror());
    a->Instantiate = sym(lib, "fmi2Instantiate", 1);
    a->FreeInstance = sym(lib, "fmi2FreeInstance", 1);
    a->SetupExperiment = sym(lib, "fmi2SetupExperiment", 1);
    a->EnterInitializationMode = sym(lib, "fmi2EnterInitializationMode", 1);
    a->ExitInitializationMode = sym(lib, "fmi2ExitInitializationMode", 1);
    a->Terminate = sym(lib, "fmi2Terminate", 1);
    a->GetReal = sym(lib, "fmi2GetReal", 1);
    a->GetInteger = sym(lib, "fmi2GetInteger", 1);
    a->GetBoolean = sym(lib, "fmi2GetBoolean", 1);
    a->SetReal = sym(lib, "fmi2SetReal", 1);
    a->SetInteger = sym(lib, "fmi2SetInteger", 1);
    a->SetBoolean = sym(lib, "fmi2SetBoolean", 1);
    a->SetString = sym(lib, "fmi2SetString", 1);
    a->GetString = sym(lib, "fmi2GetString", 0);
    a->DoStep = sym(lib, "fmi2DoStep", 1);
    a->GetRealStatus = sym(lib, "fmi2GetRealStatus", 0);
    a->GetBooleanStatus = sym(lib, "fmi2GetBooleanStatus", 0);
    return lib;
}

#define URI_MAX (3 * PATH_MAX + 32)
/* file://<dir>/resources, percent-encoded, into uri (URI_MAX); on Windows C:\\a\\b becomes
 * file:///C:/a/b */
static void resource_uri(const char *dir, char *uri) {
    char *u = uri;
#ifdef _WIN32
    u += sprintf(u, dir[0] && dir[1] == ':' ? "file:///" : "file://");
    const char *keep = "-._~/:";
#else
    u += sprintf(u, "file://");
    const char *keep = "-._~/";
#endif
    for (const unsigned char *p = (const unsigned char *)dir; *p; p++) {
        unsigned char c = *p;
#ifdef _WIN32
        if (c == '\\') c = '/';
#endif
        u += (strchr(keep, c) || (c >= '0' && c <= '9') || ((c | 32) >= 'a' && (c | 32) <= 'z'))
                 ? sprintf(u, "%c", c) : sprintf(u, "%%%02X", c);
    }
    sprintf(u, "/resources");
}

/* ---- system mode: several FMUs connected, from a plan file ---------------------------------
 * fmi2host --system PLAN --output-file CSV runs the FMUs of PLAN connected, with the schedule
 * the plan spells out. Python lowers the plan from an SSP (python -m verification.interop export
 * c-host); this host only executes it. The plan is plain text, one directive a line, fields
 * separated by blanks ('#' starts a comment line):
 *
 *   fmi2host-plan 2
 *   experiment START STOP STEP            t_n = START + n STEP, n = 0 .. round((STOP-START)/STEP)
 *                                         (finite, START < STOP, STEP > 0, at most MAX_STEPS)
 *   fmu NAME PATH                         instantiation, initialization and fmi2DoStep order
 *                                         (PATH: a .fmu or an unzipped folder; relative to PLAN)
 *   start NAME TYPE VARIABLE VALUE        set after fmi2EnterInitializationMode, in plan order
 *                                         (TYPE Real|Integer|Boolean|String; a String VALUE is
 *                                         the rest of the line)
 *   get NAME TYPE VARIABLE...             an exchange step: one fmi2Get<TYPE> call reading the
 *                                         outputs into the slots NAME.VARIABLE
 *   set NAME TYPE VARIABLE=SLOT...        an exchange step: one fmi2Set<TYPE> call setting the
 *                                         inputs from slots (Real, Integer, Boolean)
 *   record COLUMN...                      CSV columns: a slot, or NAME.VARIABLE of any numeric
 *                                         variable, read with fmi2Get<TYPE> at each row
 *   end                                   the last line: a plan without it is truncated and
 *                                         refused (nothing may follow it)
 *
 * The run, as our master's (cosim/algorithm.py, Gauss-Seidel): per FMU in order fmi2Instantiate
 * (visible false, loggingOn true), fmi2SetupExperiment(no tolerance, START, STOP),
 * fmi2EnterInitializationMode, its start values; then fmi2ExitInitializationMode for each; the
 * exchange; then for n = 0 .. N: record(t_n), and unless n = N, fmi2DoStep(t_n, STEP) for each
 * FMU in order, t_n+1 = START + (n+1) STEP, the exchange. Every status worse than fmi2Warning
 * ends the run (exit 4; fmi2DoStep's fmi2Discard: exit 5), and so does a Real output that is
 * NaN or infinite (exit 4, naming the FMU and the output); the rows so far are written.
 * --start-values-out FILE: after the last row, each start value read back with fmi2Get<TYPE>
 * (NAME.VARIABLE TAB TYPE TAB value), what the FMU holds.
 */
typedef struct {
    char *name;
    Model m;
    char dir[PATH_MAX];
    void *lib;
    Fmi2Api api;
    fmi2Component comp;
} Unit;

typedef struct { size_t unit; Variable *var; char *value; } StartValue;

typedef struct {
    int is_set;
    size_t unit, n;
    VarType type;
    fmi2ValueReference *vr;
    size_t *slot;       /* get: where each value goes; set: where each comes from */
    Variable **vars;
    double *reals;      /* the C buffer of a Real call */
    fmi2Integer *ints;  /* the C buffer of an Integer or Boolean call */
} Transfer;

typedef struct { size_t slot, unit; Variable *var; } Column; /* var: read at record time */

typedef struct {
    double start, stop, step;
    Unit *units;
    size_t nunits;
    StartValue *starts;
    size_t nstarts;
    Transfer *xfers;
    size_t nxfers;
    char **slot_names;
    double *slots;
    size_t nslots;
    Column *cols;
    char **col_names;
    size_t ncols;
} Plan;

static void *grow(void *p, size_t n, size_t size) { /* room for element n (0-based) */
    p = realloc(p, (n + 1) * size);
    if (!p) die(1, "out of memory");
    return p;
}

static VarType plan_type(const char *plan, size_t line, const char *t) {
    if (!strcmp(t, "Real")) return T_REAL;
    if (!strcmp(t, "Integer")) return T_INTEGER;
    if (!strcmp(t, "Boolean")) return T_BOOLEAN;
    if (!strcmp(t, "String")) return T_STRING;
    die(1, "%s:%zu: type %s: must be Real, Integer, Boolean or String", plan, line, t);
    return T_REAL;
}

static size_t unit_named(Plan *p, const char *plan, size_t line, const char *name) {
    for (size_t i = 0; i < p->nunits; i++)
        if (!strcmp(p->units[i].name, name)) return i;
    die(1, "%s:%zu: no fmu %s before this line", plan, line, name);
    return 0;
}

static Variable *unit_var(Unit *u, const char *plan, size_t line, const char *name, VarType t) {
    Variable *v = find_var(&u->m, name);
    if (!v) die(1, "%s:%zu: %s is not a variable of %s", plan, line, name, u->name);
    VarType have = v->type == T_ENUM ? T_INTEGER : v->type;
    if (have != t)
        die(1, "%s:%zu: %s.%s has another type than the plan says", plan, line, u->name, name);
    return v;
}

static size_t slot_named(Plan *p, const char *name, int create) {
    for (size_t i = 0; i < p->nslots; i++)
        if (!strcmp(p->slot_names[i], name)) return i;
    if (!create) return SIZE_MAX;
    p->slot_names = grow(p->slot_names, p->nslots, sizeof *p->slot_names);
    p->slots = grow(p->slots, p->nslots, sizeof *p->slots);
    p->slot_names[p->nslots] = xstrdup(name);
    p->slots[p->nslots] = 0.0;
    return p->nslots++;
}

static char *next_field(char **s) { /* the next blank-separated field of *s, or NULL */
    char *f = *s + strspn(*s, " \t");
    if (!*f) return NULL;
    char *end = f + strcspn(f, " \t");
    *s = *end ? end + 1 : end;
    *end = '\0';
    return f;
}

/* unzip (into a folder of the host's scratch root) or take the folder; read the model */
static void open_unit(Unit *u, const char *path, size_t index) {
    struct stat st;
    if (stat(path, &st) != 0) die(1, "%s: %s", path, strerror(errno));
    if (S_ISDIR(st.st_mode)) {
        if (!realpath(path, u->dir)) die(1, "%s: %s", path, strerror(errno));
    } else {
#ifdef FMI2HOST_NO_ZIP
        (void)index;
        die(1, "%s: this build of fmi2host cannot unzip (no minizip): give the unzipped FMU "
            "folder in the plan", path);
#else
        if (!extracted_dir[0]) {
            const char *tmp = getenv("TMPDIR");
            snprintf(extracted_dir, sizeof extracted_dir, "%s/fmi2host.XXXXXX",
                     tmp && *tmp ? tmp : "/tmp");
            if (!mkdtemp(extracted_dir)) die(1, "mkdtemp %s: %s", extracted_dir, strerror(errno));
        }
        char folder[PATH_MAX + 32];
        snprintf(folder, sizeof folder, "%s/%zu/", extracted_dir, index);
        mkdirs(folder);
        unzip_fmu(path, folder);
        if (!realpath(folder, u->dir)) die(1, "%s: %s", folder, strerror(errno));
#endif
    }
    read_model(u->dir, &u->m);
}

/* the next line of f into *line (grown as needed; cap: its size); 0 at the end of the file */
static int read_line(FILE *f, char **line, size_t *cap) {
    size_t len = 0;
    if (!*line) die(1, "out of memory");
    (*line)[0] = '\0';
    while (fgets(*line + len, (int)(*cap - len), f)) {
        len += strlen(*line + len);
        if (len && (*line)[len - 1] == '\n') return 1;
        if (len + 1 < *cap) return 1; /* the last line, without a line end */
        *line = realloc(*line, *cap *= 2);
        if (!*line) die(1, "out of memory");
    }
    return len > 0;
}

#define PLAN_VERSION "2"
/* The most communication steps a run may take: bounds the work and the CSV (a plan or a
 * command line of `0 1e12 1e-3` is refused, not run for days into terabytes). */
#define MAX_STEPS 100000000L

static void check_experiment(const char *where, size_t line, double start, double stop,
                             double step) {
    if (!(stop > start) || !(step > 0))
        die(1, "%s:%zu: experiment %.17g %.17g %.17g: need START < STOP and STEP > 0", where, line,
            start, stop, step);
    double n = (stop - start) / step;
    if (!(n <= (double)MAX_STEPS))
        die(1, "%s:%zu: experiment %.17g %.17g %.17g: %.3g steps, more than this host's limit "
            "of %ld", where, line, start, stop, step, n, MAX_STEPS);
}

static void read_plan(const char *plan, Plan *p) {
    FILE *f = fopen(plan, "r");
    if (!f) die(1, "%s: %s", plan, strerror(errno));
    char base[PATH_MAX];
    snprintf(base, sizeof base, "%s", plan);
    char *slash = strrchr(base, '/');
    if (slash) *slash = '\0'; else snprintf(base, sizeof base, ".");
    size_t cap = 4096, lineno = 0;
    char *line = malloc(cap);
    int version = 0, experiment = 0, ended = 0;
    while (read_line(f, &line, &cap)) {
        lineno++;
        line[strcspn(line, "\r\n")] = '\0';
        char *rest = line, *what = next_field(&rest);
        if (!what || what[0] == '#') continue;
        if (ended) die(1, "%s:%zu: %s after `end`", plan, lineno, what);
        if (!strcmp(what, "fmi2host-plan")) {
            char *v = next_field(&rest);
            if (!v || strcmp(v, PLAN_VERSION)) die(1, "%s:%zu: plan version %s, this host reads "
                                                   PLAN_VERSION, plan, lineno, v ? v : "?");
            version = 1;
        } else if (!version) {
            die(1, "%s:%zu: the first directive must be `fmi2host-plan " PLAN_VERSION "`", plan,
                lineno);
        } else if (!strcmp(what, "end")) {
            ended = 1;
        } else if (!strcmp(what, "experiment")) {
            char *a = next_field(&rest), *b = next_field(&rest), *c = next_field(&rest);
            if (!c || next_field(&rest)) die(1, "%s:%zu: experiment START STOP STEP", plan, lineno);
            char where[64];
            snprintf(where, sizeof where, "line %zu: experiment START", lineno);
            p->start = strict_real(a, where);
            snprintf(where, sizeof where, "line %zu: experiment STOP", lineno);
            p->stop = strict_real(b, where);
            snprintf(where, sizeof where, "line %zu: experiment STEP", lineno);
            p->step = strict_real(c, where);
            check_experiment(plan, lineno, p->start, p->stop, p->step);
            experiment = 1;
        } else if (!strcmp(what, "fmu")) {
            char *name = next_field(&rest), *path = next_field(&rest);
            if (!path) die(1, "%s:%zu: fmu NAME PATH", plan, lineno);
            char full[2 * PATH_MAX];
            snprintf(full, sizeof full, "%s%s%s", path[0] == '/' ? "" : base,
                     path[0] == '/' ? "" : "/", path);
            p->units = grow(p->units, p->nunits, sizeof *p->units);
            Unit *u = &p->units[p->nunits];
            memset(u, 0, sizeof *u);
            u->name = xstrdup(name);
            open_unit(u, full, p->nunits);
            p->nunits++;
        } else if (!strcmp(what, "start")) {
            char *name = next_field(&rest), *type = next_field(&rest), *var = next_field(&rest);
            if (!var) die(1, "%s:%zu: start NAME TYPE VARIABLE VALUE", plan, lineno);
            VarType t = plan_type(plan, lineno, type);
            char *value = t == T_STRING ? rest : next_field(&rest);
            if (!value) die(1, "%s:%zu: start %s %s: no value", plan, lineno, name, var);
            size_t k = unit_named(p, plan, lineno, name);
            p->starts = grow(p->starts, p->nstarts, sizeof *p->starts);
            p->starts[p->nstarts++] = (StartValue){k, unit_var(&p->units[k], plan, lineno, var, t),
                                                  xstrdup(value)};
        } else if (!strcmp(what, "get") || !strcmp(what, "set")) {
            char *name = next_field(&rest), *type = next_field(&rest), *field;
            if (!type) die(1, "%s:%zu: %s NAME TYPE ...", plan, lineno, what);
            Transfer x = {.is_set = what[0] == 's', .unit = unit_named(p, plan, lineno, name),
                          .type = plan_type(plan, lineno, type)};
            if (x.type == T_STRING)
                die(1, "%s:%zu: String connections are not supported", plan, lineno);
            Unit *u = &p->units[x.unit];
            while ((field = next_field(&rest))) {
                char *src = NULL, key[1024];
                if (x.is_set) {
                    src = strchr(field, '=');
                    if (!src) die(1, "%s:%zu: set ... VARIABLE=SLOT, not %s", plan, lineno, field);
                    *src++ = '\0';
                }
                x.vars = grow(x.vars, x.n, sizeof *x.vars);
                x.vr = grow(x.vr, x.n, sizeof *x.vr);
                x.slot = grow(x.slot, x.n, sizeof *x.slot);
                x.vars[x.n] = unit_var(u, plan, lineno, field, x.type);
                x.vr[x.n] = x.vars[x.n]->vr;
                snprintf(key, sizeof key, "%s.%s", u->name, field);
                x.slot[x.n] = x.is_set ? slot_named(p, src, 0) : slot_named(p, key, 1);
                if (x.slot[x.n] == SIZE_MAX)
                    die(1, "%s:%zu: %s is no output read by a get before this line", plan, lineno,
                        src);
                x.n++;
            }
            x.reals = calloc(x.n + 1, sizeof *x.reals);
            x.ints = calloc(x.n + 1, sizeof *x.ints);
            if (!x.reals || !x.ints) die(1, "out of memory");
            p->xfers = grow(p->xfers, p->nxfers, sizeof *p->xfers);
            p->xfers[p->nxfers++] = x;
        } else if (!strcmp(what, "record")) {
            char *col;
            while ((col = next_field(&rest))) {
                Column c = {.slot = slot_named(p, col, 0)};
                if (c.slot == SIZE_MAX) {
                    char *dot = strchr(col, '.');
                    if (!dot) die(1, "%s:%zu: record %s: not NAME.VARIABLE", plan, lineno, col);
                    *dot = '\0';
                    c.unit = unit_named(p, plan, lineno, col);
                    c.var = find_var(&p->units[c.unit].m, dot + 1);
                    if (!c.var || c.var->type == T_STRING)
                        die(1, "%s:%zu: record %s.%s: not a numeric variable", plan, lineno, col,
                            dot + 1);
                    *dot = '.';
                }
                p->cols = grow(p->cols, p->ncols, sizeof *p->cols);
                p->col_names = grow(p->col_names, p->ncols, sizeof *p->col_names);
                p->cols[p->ncols] = c;
                p->col_names[p->ncols++] = xstrdup(col);
            }
        } else {
            die(1, "%s:%zu: unknown directive %s", plan, lineno, what);
        }
    }
    free(line);
    fclose(f);
    if (!version || !experiment || !p->nunits)
        die(1, "%s: needs `fmi2host-plan " PLAN_VERSION "`, an experiment and at least one fmu",
            plan);
    if (!ended) die(1, "%s: no `end` line: the plan is truncated", plan);
}

static void sys_check(Plan *p, size_t k, fmi2Status s, const char *call) {
    check_call(&p->units[k].api, p->units[k].comp, p->units[k].name, 1, s, call);
}

static void sys_exchange(Plan *p) {
    for (size_t i = 0; i < p->nxfers; i++) {
        Transfer *x = &p->xfers[i];
        Unit *u = &p->units[x->unit];
        if (x->is_set) {
            for (size_t j = 0; j < x->n; j++) {
                double v = p->slots[x->slot[j]];
                if (x->type == T_REAL) x->reals[j] = v;
                else x->ints[j] = (fmi2Integer)v; /* numpy's unsafe cast: toward zero */
            }
            fmi2Status s = x->type == T_REAL ? u->api.SetReal(u->comp, x->vr, x->n, x->reals)
                         : x->type == T_INTEGER ? u->api.SetInteger(u->comp, x->vr, x->n, x->ints)
                         : u->api.SetBoolean(u->comp, x->vr, x->n, x->ints);
            sys_check(p, x->unit, s, x->type == T_REAL ? "fmi2SetReal" : x->type == T_INTEGER
                      ? "fmi2SetInteger" : "fmi2SetBoolean");
            continue;
        }
        fmi2Status s = x->type == T_REAL ? u->api.GetReal(u->comp, x->vr, x->n, x->reals)
                     : x->type == T_INTEGER ? u->api.GetInteger(u->comp, x->vr, x->n, x->ints)
                     : u->api.GetBoolean(u->comp, x->vr, x->n, x->ints);
        sys_check(p, x->unit, s, x->type == T_REAL ? "fmi2GetReal" : x->type == T_INTEGER
                  ? "fmi2GetInteger" : "fmi2GetBoolean");
        for (size_t j = 0; j < x->n; j++) {
            double v = x->type == T_REAL ? x->reals[j] : (double)x->ints[j];
            if (!isfinite(v)) {
                fprintf(stderr, "fmi2host: %s: output %s = %g is not finite (fmi2GetReal)\n",
                        u->name, x->vars[j]->name, v);
                remove_extracted();
                exit(4);
            }
            p->slots[x->slot[j]] = v;
        }
    }
}

static void sys_record(Plan *p, FILE *out, double t) {
    fprintf(out, "%.17g", t);
    for (size_t i = 0; i < p->ncols; i++) {
        Column *c = &p->cols[i];
        double v;
        if (!c->var) {
            v = p->slots[c->slot];
        } else {
            Unit *u = &p->units[c->unit];
            fmi2ValueReference vr = c->var->vr;
            fmi2Real x = 0;
            fmi2Integer n = 0;
            fmi2Status s = c->var->type == T_REAL ? u->api.GetReal(u->comp, &vr, 1, &x)
                         : c->var->type == T_BOOLEAN ? u->api.GetBoolean(u->comp, &vr, 1, &n)
                         : u->api.GetInteger(u->comp, &vr, 1, &n);
            sys_check(p, c->unit, s, "fmi2Get (record)");
            v = c->var->type == T_REAL ? x : (double)n;
        }
        fprintf(out, ",%.17g", v);
    }
    fputc('\n', out);
}

static void sys_read_back(Plan *p, const char *file) {
    FILE *f = fopen(file, "wb");
    if (!f) die(1, "%s: %s", file, strerror(errno));
    for (size_t i = 0; i < p->nstarts; i++) {
        StartValue *sv = &p->starts[i];
        Unit *u = &p->units[sv->unit];
        fmi2ValueReference vr = sv->var->vr;
        fprintf(f, "%s.%s\t", u->name, sv->var->name);
        if (sv->var->type == T_REAL) {
            fmi2Real x;
            sys_check(p, sv->unit, u->api.GetReal(u->comp, &vr, 1, &x), "fmi2GetReal");
            fprintf(f, "Real\t%.17g\n", x);
        } else if (sv->var->type == T_BOOLEAN) {
            fmi2Boolean x;
            sys_check(p, sv->unit, u->api.GetBoolean(u->comp, &vr, 1, &x), "fmi2GetBoolean");
            fprintf(f, "Boolean\t%s\n", x ? "true" : "false");
        } else if (sv->var->type == T_STRING) {
            fmi2String x = NULL;
            if (!u->api.GetString) die(2, "%s: no fmi2GetString", u->name);
            sys_check(p, sv->unit, u->api.GetString(u->comp, &vr, 1, &x), "fmi2GetString");
            fprintf(f, "String\t%s\n", x ? x : "");
        } else {
            fmi2Integer x;
            sys_check(p, sv->unit, u->api.GetInteger(u->comp, &vr, 1, &x), "fmi2GetInteger");
            fprintf(f, "Integer\t%d\n", x);
        }
    }
    fclose(f);
}

/* --system: returns the exit status (failures exit from where they happen) */
static int run_system(const char *plan_file, const char *output_file, const char *read_back,
                      double start, double stop, double step, int global) {
    Plan p = {0};
    read_plan(plan_file, &p);
    if (!isnan(start)) p.start = start;
    if (!isnan(stop)) p.stop = stop;
    if (!isnan(step)) p.step = step;
    check_experiment("the run", 0, p.start, p.stop, p.step);
    long n_steps = lround((p.stop - p.start) / p.step);
    FILE *out = fopen(output_file, "wb"); /* "\n" line ends on Windows too */
    if (!out) die(1, "%s: %s", output_file, strerror(errno));
    fprintf(out, "\"time\"");
    for (size_t i = 0; i < p.ncols; i++) fprintf(out, ",\"%s\"", p.col_names[i]);
    fputc('\n', out);

    static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    for (size_t k = 0; k < p.nunits; k++) {
        Unit *u = &p.units[k];
        char lib_path[PATH_MAX + 64], uri[URI_MAX];
        u->lib = load_library(u->dir, u->m.identifier, global, &u->api, lib_path);
        resource_uri(u->dir, uri);
        u->comp = u->api.Instantiate(u->name, fmi2CoSimulation, u->m.guid, uri, &callbacks, 0, 1);
        if (!u->comp) die(3, "%s: fmi2Instantiate returned NULL", u->name);
        sys_check(&p, k, u->api.SetupExperiment(u->comp, 0, 0.0, p.start, 1, p.stop),
                  "fmi2SetupExperiment");
        sys_check(&p, k, u->api.EnterInitializationMode(u->comp), "fmi2EnterInitializationMode");
        for (size_t i = 0; i < p.nstarts; i++)
            if (p.starts[i].unit == k)
                set_value_in(&u->api, u->comp, u->name, 1, p.starts[i].var, p.starts[i].value);
    }
    for (size_t k = 0; k < p.nunits; k++)
        sys_check(&p, k, p.units[k].api.ExitInitializationMode(p.units[k].comp),
                  "fmi2ExitInitializationMode");
    sys_exchange(&p);
    double t = p.start + 0.0 * p.step;
    for (long n = 0;; n++) {
        sys_record(&p, out, t);
        if (n == n_steps) break;
        for (size_t k = 0; k < p.nunits; k++) {
            Unit *u = &p.units[k];
            fmi2Status s = u->api.DoStep(u->comp, t, p.step, 1);
            if (s == fmi2Discard) {
                fclose(out);
                fprintf(stderr, "fmi2host: %s: fmi2DoStep(%.17g, %.17g) returned fmi2Discard\n",
                        u->name, t, p.step);
                remove_extracted();
                exit(5);
            }
            sys_check(&p, k, s, "fmi2DoStep");
        }
        t = p.start + (double)(n + 1) * p.step;
        sys_exchange(&p);
    }
    if (fclose(out) != 0) die(1, "%s: %s", output_file, strerror(errno));
    if (read_back) sys_read_back(&p, read_back);
    for (size_t k = 0; k < p.nunits; k++) {
        sys_check(&p, k, p.units[k].api.Terminate(p.units[k].comp), "fmi2Terminate");
        p.units[k].api.FreeInstance(p.units[k].comp);
    }
    for (size_t k = 0; k < p.nunits; k++) dlclose(p.units[k].lib);
    remove_extracted();
    return 0;
}

static void usage(void) {
    fputs("usage: fmi2host [options] FMU\n"
          "  --start-time T            (default: DefaultExperiment, else 0)\n"
          "  --stop-time T             (default: DefaultExperiment, else 1)\n"
          "  --output-interval H       communication step (default: DefaultExperiment stepSize)\n"
          "  --tolerance R             passed to fmi2SetupExperiment\n"
          "  --start-value NAME VALUE  set before initialization (repeatable)\n"
          "  --input-file CSV          time + input columns\n"
          "  --output-file CSV         time + outputs (default: all outputs)\n"
          "  --output-variable NAME    record NAME (repeatable)\n"
          "  --logging-on              loggingOn = fmi2True in fmi2Instantiate\n"
          "  --instance-name NAME      (default: the model identifier)\n"
          "  --instances N             instantiate, run and free N times in turn (default 1)\n"
          "  --teardown full|keep-library|no-free|quick-exit   (default: full)\n"
          "  --dlopen-global           dlopen with RTLD_GLOBAL (default RTLD_LOCAL)\n"
          "  --finalize-python         call a pythonfmu FMU's finalizePythonInterpreter() after\n"
          "                            the last fmi2FreeInstance (a host-side workaround)\n"
          "   or: fmi2host --system PLAN --output-file CSV [--start-time T] [--stop-time T]\n"
          "                [--output-interval H] [--start-values-out FILE] [--dlopen-global]\n"
          "  --system PLAN             several FMUs connected, as the plan says (system mode)\n"
          "  --start-values-out FILE   after the run, the plan's start values read back\n",
          stderr);
    exit(1);
}

int main(int argc, char **argv) {
    const char *fmu = NULL, *input_file = NULL, *output_file = NULL, *instance = NULL;
    const char *system_plan = NULL, *read_back = NULL;
    const char *teardown = "full";
    double start = NAN, stop = NAN, step = NAN, tolerance = NAN;
    int logging = 0, global = 0, finalize_python = 0;
    long instances = 1;
    const char **start_names = calloc((size_t)argc, sizeof(char *));
    const char **start_values = calloc((size_t)argc, sizeof(char *));
    const char **out_names = calloc((size_t)argc, sizeof(char *));
    size_t nstart = 0, nout = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int more = i + 1 < argc;
        if (!strcmp(a, "--start-time") && more) start = strict_real(argv[++i], "--start-time");
        else if (!strcmp(a, "--stop-time") && more) stop = strict_real(argv[++i], "--stop-time");
        else if (!strcmp(a, "--output-interval") && more) step = strict_real(argv[++i], "--output-interval");
        else if (!strcmp(a, "--tolerance") && more) tolerance = strict_real(argv[++i], "--tolerance");
        else if (!strcmp(a, "--input-file") && more) input_file = argv[++i];
        else if (!strcmp(a, "--output-file") && more) output_file = argv[++i];
        else if (!strcmp(a, "--output-variable") && more) out_names[nout++] = argv[++i];
        else if (!strcmp(a, "--instance-name") && more) instance = argv[++i];
        else if (!strcmp(a, "--teardown") && more) teardown = argv[++i];
        else if (!strcmp(a, "--instances") && more) instances = strict_integer(argv[++i], "--instances");
        else if (!strcmp(a, "--system") && more) system_plan = argv[++i];
        else if (!strcmp(a, "--start-values-out") && more) read_back = argv[++i];
        else if (!strcmp(a, "--start-value") && i + 2 < argc) {
            start_names[nstart] = argv[++i];
            start_values[nstart++] = argv[++i];
        } else if (!strcmp(a, "--logging-on")) logging = 1;
        else if (!strcmp(a, "--dlopen-global")) global = 1;
        else if (!strcmp(a, "--finalize-python")) finalize_python = 1;
        else if (a[0] == '-' || fmu) usage();
        else fmu = a;
    }
    if (system_plan) {
        if (fmu || !output_file || input_file || nstart || nout) usage();
        return run_system(system_plan, output_file, read_back, start, stop, step, global);
    }
    if (!fmu) usage();
    if (strcmp(teardown, "full") && strcmp(teardown, "keep-library") && strcmp(teardown, "no-free")
        && strcmp(teardown, "quick-exit"))
        usage();
    if (instances < 1) usage();

    /* unzip (or take the folder as it is) */
    struct stat st;
    if (stat(fmu, &st) != 0) die(1, "%s: %s", fmu, strerror(errno));
    char dir[PATH_MAX], tmpl[PATH_MAX];
    if (!S_ISDIR(st.st_mode)) {
#ifdef FMI2HOST_NO_ZIP
        (void)tmpl;
        die(1, "%s: this build of fmi2host cannot unzip (no minizip): pass the unzipped FMU folder",
            fmu);
#else
        const char *tmp = getenv("TMPDIR");
        snprintf(tmpl, sizeof tmpl, "%s/fmi2host.XXXXXX", tmp && *tmp ? tmp : "/tmp");
        if (!mkdtemp(tmpl)) die(1, "mkdtemp %s: %s", tmpl, strerror(errno));
        snprintf(extracted_dir, sizeof extracted_dir, "%s", tmpl);
        unzip_fmu(fmu, tmpl);
        if (!realpath(tmpl, dir)) die(1, "%s: %s", tmpl, strerror(errno));
#endif
    } else if (!realpath(fmu, dir)) {
        die(1, "%s: %s", fmu, strerror(errno));
    }

    Model m = {0};
    read_model(dir, &m);
    if (isnan(start)) start = m.has_start ? m.start : 0.0;
    if (isnan(stop)) stop = m.has_stop ? m.stop : 1.0;
    if (isnan(step)) step = m.has_step ? m.step : (stop - start) / 500;
    if (!(step > 0) || !(stop >= start)) die(1, "need stop >= start and a step > 0");
    if (!((stop - start) / step <= (double)MAX_STEPS))
        die(1, "--stop-time %.17g, --output-interval %.17g: %.3g steps, more than this host's "
            "limit of %ld", stop, step, (stop - start) / step, MAX_STEPS);

    Variable **outs;
    if (nout) {
        outs = calloc(nout, sizeof *outs);
        for (size_t i = 0; i < nout; i++)
            if (!(outs[i] = find_var(&m, out_names[i])))
                die(1, "%s is not a variable of %s", out_names[i], m.identifier);
    } else {
        outs = calloc(m.nvars + 1, sizeof *outs);
        for (size_t i = 0; i < m.nvars; i++)
            if (m.vars[i].is_output && m.vars[i].type != T_STRING) outs[nout++] = &m.vars[i];
    }
    Input in = {0};
    if (input_file) read_input(input_file, &m, &in);

    /* load; instantiate with the file:// URI of the resources folder */
    char lib_path[PATH_MAX + 64], uri[URI_MAX];
    void *lib = load_library(dir, m.identifier, global, &api, lib_path);
    resource_uri(dir, uri);
    int code = 0;
    for (long k = 0; k < instances && code == 0; k++) { /* --instances: one after the other */
    in.cursor = 0;
    static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    comp = api.Instantiate(instance ? instance : m.identifier, fmi2CoSimulation, m.guid, uri,
                           &callbacks, 0, logging);
    if (!comp)
        die(3, "fmi2Instantiate returned NULL%s", logging ? "" :
            " (the FMU's messages are shown only with --logging-on)");

    /* initialize */
    int has_tol = !isnan(tolerance);
    check(api.SetupExperiment(comp, has_tol, has_tol ? tolerance : 0.0, start, 1, stop),
          "fmi2SetupExperiment");
    for (size_t i = 0; i < nstart; i++) {
        Variable *v = find_var(&m, start_names[i]);
        if (!v) die(1, "%s is not a variable of %s", start_names[i], m.identifier);
        set_value(v, start_values[i]);
    }
    check(api.EnterInitializationMode(comp), "fmi2EnterInitializationMode");
    if (in.nrows) apply_input(&in, start, 0);
    check(api.ExitInitializationMode(comp), "fmi2ExitInitializationMode");

    FILE *out = NULL;
    if (output_file) {
        out = fopen(output_file, "wb"); /* "\n" line ends on Windows too */
        if (!out) die(1, "%s: %s", output_file, strerror(errno));
        fprintf(out, "\"time\"");
        for (size_t i = 0; i < nout; i++) fprintf(out, ",\"%s\"", outs[i]->name);
        fputc('\n', out);
    }
    double t = start;
    record(out, outs, nout, t);
    for (long n = 0;;) { /* fmpy's simulateCS loop; n counts the regular steps */
        if (t > stop || isclose(t, stop)) break;
        double regular = start + (double)(n + 1) * step, next = regular;
        double event = in.nrows ? next_event(&in, t) : INFINITY;
        if (next > event && !isclose(next, event)) next = event;
        if (next > stop && !isclose(next, stop)) next = stop;
        if (in.nrows) apply_input(&in, t, 1);
        fmi2Status s = api.DoStep(comp, t, next - t, 1);
        if (s == fmi2Discard) {
            fmi2Real last = t;
            fmi2Boolean terminated = 0;
            if (api.GetBooleanStatus) api.GetBooleanStatus(comp, fmi2Terminated, &terminated);
            if (api.GetRealStatus) api.GetRealStatus(comp, fmi2LastSuccessfulTime, &last);
            fprintf(stderr, "fmi2host: fmi2DoStep(%.17g, %.17g) returned fmi2Discard "
                    "(terminated = %d, last successful time = %.17g)\n", t, next - t, terminated,
                    last);
            code = 5;
            break;
        }
        check(s, "fmi2DoStep");
        t = next;
        record(out, outs, nout, t);
        if (isclose(t, regular)) n++;
    }
    if (out) fclose(out);
    check(api.Terminate(comp), "fmi2Terminate");

    if (strcmp(teardown, "no-free")) api.FreeInstance(comp);
    } /* instances */

    /* tear down */
    if (finalize_python) { /* pythonfmu's exported clean-up, before any exit handler runs */
        void (*finalize)(void) = (void (*)(void))dlsym(lib, "finalizePythonInterpreter");
        if (!finalize) die(2, "--finalize-python: %s has no finalizePythonInterpreter", lib_path);
        finalize();
    }
    if (!strcmp(teardown, "full") || !strcmp(teardown, "quick-exit")) {
        if (dlclose(lib) != 0) fprintf(stderr, "fmi2host: dlclose: %s\n", dlerror());
    }
    remove_extracted();
    fflush(stdout);
    fflush(stderr);
    if (!strcmp(teardown, "quick-exit")) _exit(code);
    return code;
}
