"""The command line: the only room that knows arguments, terminals and exit codes.

- :mod:`~cartpend_ocp.cli.main`: :func:`~cartpend_ocp.cli.main.main`, the exit codes of errors;
- :mod:`~cartpend_ocp.cli.codes`: the exit codes and :class:`~cartpend_ocp.cli.codes.BadInputError`;
- :mod:`~cartpend_ocp.cli.parser`: the parser, every subcommand's options;
- :mod:`~cartpend_ocp.cli.commands`: what each subcommand does;
- :mod:`~cartpend_ocp.cli.terminal`: what it prints for people.
"""
