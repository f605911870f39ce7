"""The C toolchain below the FMUs and the batch engine: target platforms and compiler flags
(:mod:`.platforms`), compiling for this machine (:mod:`.compile`), and the C physics as a shared
library bound with ctypes (:mod:`.physics_library`)."""
