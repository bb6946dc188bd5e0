"""The scene stage's errors: bad scene files, bad requests for scenes, builds that cannot run.

Every one is a ``SceneError`` (a ValueError), which the commands report in one line
(``gesjax.errors``)."""


class SceneError(ValueError):
    """A scene file, the manifest or a request for scenes is bad; the message names it."""


class BuildError(SceneError):
    """A build that would damage what is there, or cannot write where it is asked to."""


class SceneBuildError(SceneError):
    """A generated scene breaks the catalog (an unknown variant, a colour outside [0, 1]);
    the message names the scene and the object."""


class GenerationError(SceneError):
    """No room meeting the generator's requirements came out of the attempts allowed."""
