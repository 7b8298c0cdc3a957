"""Training, evaluation and the commands, each ``python -m wedge_env.training.MODULE``."""

import sys as _sys

if _sys.argv[:1] == ["-m"]:  # python -m wedge_env.training.MODULE is being located
    from wedge_env.training.entry import explain_missing_extras

    explain_missing_extras()
