"""``python -m workbench``: the command line (also the entry point under MPI).

Guarded, because ``mpi4py.futures`` workers import the main module under another name
(``__worker__``) to resolve pickled functions; they must not run the command line.

An interrupted command (exit code 130) ends the process at once (``os._exit``, its streams
flushed, its files already committed or removed): CPython's ``-m`` otherwise turns a
KeyboardInterrupt that once ended code run by ``exec`` of a string (numba builds some of
its functions so), even though caught, into an exit by SIGINT instead of the code given
(``Py_RunMain`` checks ``unhandled_keyboard_interrupt`` after the module; measured: exit
-2 for a SIGTERM 0.7 s into ``python -m workbench simulate``). The ``workbench`` script exits
through ``Py_Exit`` and is not affected.
"""

from workbench.app.cli import main

if __name__ == "__main__":
    code = main()
    if code == 130:
        import os

        from workbench.app.processes import flush_streams

        flush_streams()
        os._exit(code)
    raise SystemExit(code)
