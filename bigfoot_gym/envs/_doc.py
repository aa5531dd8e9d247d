"""Task docstrings complete with the base environment's shared sections.

Each task class documents what it changes (Description, Observation Space additions, Rewards,
Episode End, Arguments, Version History); `with_base_sections` appends the sections it leaves
out (Action Space, Triggers, Starting State, Rendering, ...) from `BigFootEnv`'s docstring, so
that every registered class carries the full Gymnasium manual and the shared text lives in one
place.
"""

from __future__ import annotations

import inspect

#: The sections every environment class documents, in order.
SECTIONS = (
    "Description",
    "Action Space",
    "Triggers",
    "Observation Space",
    "Rewards",
    "Starting State",
    "Episode End",
    "Contacts",
    "Arguments",
    "Rendering",
    "Version History",
)


def _split(doc: str) -> tuple[str, dict[str, str]]:
    """(summary, {section title: body}) of a docstring with ``## Title`` headings.

    A parenthesis after the title is dropped: ``## Triggers (`trigger`)`` is "Triggers".
    """
    text = inspect.cleandoc(doc or "")
    head, sections, title, body = [], {}, None, []
    for line in text.splitlines():
        if line.startswith("## "):
            if title is not None:
                sections[title] = "\n".join(body).strip("\n")
            title, body = line[3:].split(" (")[0].strip(), []
        elif title is None:
            head.append(line)
        else:
            body.append(line)
    if title is not None:
        sections[title] = "\n".join(body).strip("\n")
    return "\n".join(head).strip("\n"), sections


def with_base_sections(cls):
    """Class decorator: add the standard sections ``cls`` lacks from its nearest documented base."""
    summary, own = _split(cls.__doc__)
    inherited: dict[str, str] = {}
    for base in cls.__mro__[1:]:
        if base.__doc__ and "## " in base.__doc__:
            inherited = _split(base.__doc__)[1]
            break
    parts = [summary]
    for title in SECTIONS:
        if title in own:
            parts.append(f"## {title}\n{own[title]}")
        elif title in inherited:
            parts.append(f"## {title}\n(as in `{base.__name__}`)\n{inherited[title]}")
    for title, body in own.items():  # task-specific sections keep their place at the end
        if title not in SECTIONS:
            parts.append(f"## {title}\n{body}")
    cls.__doc__ = "\n\n".join(parts) + "\n"
    return cls
