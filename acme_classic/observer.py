"""The hooks an engine calls as it runs, with no-op defaults.

An engine (and the fracture code it calls) tells its ``observer`` what the
1991 algorithms are doing, step by step; the default ``Observer`` ignores
everything, so the core never depends on who listens.  ``trace.Tracer``
(``acme-sim --trace``) is the one observer that prints.  Like pymunk's debug
draw options: one small protocol object, kept out of the core's data.
"""


class Observer:
    """Does nothing; override the hooks you want."""

    def built(self, world):
        """The world's objects are created and defined (ch. 2)."""

    def step_started(self, step):
        """Interval ``step`` (1, 2, …) begins; step 0 is the evaluation before the first."""

    def timestep(self, world, inputs, dt, trials, why):
        """Chapter 4 chose ``dt`` from ``inputs``: ``trials`` and ``why`` as
        ``timestep.choose_timestep`` returns them."""

    def voxels(self, world):
        """The voxel lists are up to date for this evaluation (ch. 3)."""

    def collisions(self, world, collisions):
        """The collision list of this evaluation (ch. 3)."""

    def forces(self, world, engine, solution=None):
        """Every acceleration of this evaluation is found (ch. 5); ``solution``
        is the smoothed bumpers' ``bumpers.Solution`` (contact all)."""

    def chain_start(self, obj, broken=()):
        """A separation test of ``obj`` begins (Figure 6), after the springs
        ``broken`` (particle-id pairs) broke; return a
        ``log(pointer, current, appended, count)`` to follow its queue, or None."""
        return None

    def chain_end(self, obj, count, pieces):
        """The test counted ``count`` peripheral particles; ``pieces`` the
        objects it was redefined into, or None when it is whole."""


NULL = Observer()
