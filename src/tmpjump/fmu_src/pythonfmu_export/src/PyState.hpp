
#ifndef PYTHONFMU_PYTHONSTATE_HPP
#define PYTHONFMU_PYTHONSTATE_HPP

#include <Python.h>
#include <mutex>

namespace pythonfmu
{
    // tmpjump change (see ../README.md): the embedded interpreter is started once, by the first
    // fmi2Instantiate of a process that has none, and is never finalized.
    //
    // pythonfmu 0.7.0 kept the interpreter in a static std::shared_ptr<PyState> whose destructor
    // (run by exit()) woke a worker thread that called Py_Finalize while the process was already
    // tearing down, and an __attribute__((destructor)) then assigned to the destroyed shared_ptr.
    // In C hosts (fmusim, OMSimulator, the FMU Compliance Checker) that Py_Finalize segfaulted
    // after every successful run; in Python hosts valgrind showed the read of freed memory.
    // Finalizing cannot be made safe here: numpy and scipy cannot be re-initialised in one
    // process, their thread pools are still alive at exit, and the host may unload the library
    // at any time. A process reclaims the interpreter's memory when it ends.
    inline void ensurePythonInterpreter()
    {
        static std::mutex mutex;
        auto const lock = std::lock_guard{ mutex };
        if (!Py_IsInitialized()) {
            Py_InitializeEx(0); // 0: leave the host's signal handlers (SIGINT) alone
#if PY_VERSION_HEX < 0x03070000
            PyEval_InitThreads();
#endif
            // Release the GIL: every FMI call takes it with PyGILState_Ensure, from any thread.
            PyEval_SaveThread();
        }
    }

} // namespace pythonfmu

#endif //PYTHONFMU_PYTHONSTATE_HPP
