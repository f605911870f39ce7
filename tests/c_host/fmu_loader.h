/*
 * fmu_loader.h -- load an FMU's shared library on Linux, macOS and Windows alike, and name the
 * binaries/ directory of the platform this host program was compiled for. Lets the C hosts in
 * this folder be cross-compiled (zig cc) and run under wine or qemu-user.
 */
#ifndef FMU_LOADER_H
#define FMU_LOADER_H

#include <stdio.h>

#ifdef _WIN32
#include <windows.h>
typedef HMODULE fmu_library;
#define FMU_LIBRARY_SUFFIX ".dll"
#define FMU_FMI2_PLATFORM "win64"
#define FMU_FMI3_PLATFORM "x86_64-windows"
static fmu_library fmu_library_open(const char *path) { return LoadLibraryA(path); }
static void *fmu_library_symbol(fmu_library lib, const char *name) { return (void *)GetProcAddress(lib, name); }
static void fmu_library_close(fmu_library lib) { FreeLibrary(lib); }
static const char *fmu_library_error(void) {
    static char text[64];
    snprintf(text, sizeof text, "LoadLibrary failed with error %lu", (unsigned long)GetLastError());
    return text;
}
#else
#include <dlfcn.h>
typedef void *fmu_library;
#ifdef __APPLE__
#define FMU_LIBRARY_SUFFIX ".dylib"
#define FMU_FMI2_PLATFORM "darwin64"
#ifdef __aarch64__
#define FMU_FMI3_PLATFORM "aarch64-darwin"
#else
#define FMU_FMI3_PLATFORM "x86_64-darwin"
#endif
#else
#define FMU_LIBRARY_SUFFIX ".so"
#ifdef __aarch64__
#define FMU_FMI2_PLATFORM NULL /* FMI 2.0 names no ARM Linux platform */
#define FMU_FMI3_PLATFORM "aarch64-linux"
#else
#define FMU_FMI2_PLATFORM "linux64"
#define FMU_FMI3_PLATFORM "x86_64-linux"
#endif
#endif
static fmu_library fmu_library_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *fmu_library_symbol(fmu_library lib, const char *name) { return dlsym(lib, name); }
static void fmu_library_close(fmu_library lib) { dlclose(lib); }
static const char *fmu_library_error(void) { return dlerror(); }
#endif

/* <dir>/binaries/<platform>/<model><suffix> of FMI version fmi (2 or 3); 0 if this platform has none. */
static int fmu_binary_path(char *out, size_t size, const char *dir, int fmi, const char *model) {
    const char *platform = fmi == 2 ? FMU_FMI2_PLATFORM : FMU_FMI3_PLATFORM;
    if (!platform) return 0;
    snprintf(out, size, "%s/binaries/%s/%s%s", dir, platform, model, FMU_LIBRARY_SUFFIX);
    return 1;
}

#endif
