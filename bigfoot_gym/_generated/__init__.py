"""Generated code (do not edit); see bigfoot_gym.derivation.

Importing the kernels installs the one-line notice printed when they compile
(`bigfoot_gym._compile_notice`).
"""

from bigfoot_gym import _compile_notice

_compile_notice.install()
