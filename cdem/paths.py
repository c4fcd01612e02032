"""Names inside a run folder that more than one layer uses (decks, the runner, the readers).

Every deck refers to files by these relative names, so a run folder can be moved or copied to
another machine and its decks still run there under the bare ``lmp`` binary.
"""

# the run folder's copy of the bond-style plugin (bond style cdem, fix cdem/bond/breaks), loaded by
# ``plugin load`` with this relative path: no machine's absolute path and no build hash in a deck
PLUGIN_FILE = "plugin/cdem_bonds.so"
