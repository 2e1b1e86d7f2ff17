"""Arguments of the gallery scripts when the docs build runs them (sphinx-gallery ``reset_argv``)."""

import tempfile


def reset_argv(gallery_conf, script_vars):  # noqa: ANN001
    """Each script's files go to a temporary directory, not beside the script."""
    return ["--out", tempfile.mkdtemp(prefix="activevertex-gallery-")]
