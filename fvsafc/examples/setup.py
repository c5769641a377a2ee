"""What the controllers of an example share: references, fuzzy basis and the paper's gains.

:func:`example_setup` gives the registry entry of a built-in example
(:class:`fvsafc.examples.registry.Example`), which
:func:`fvsafc.control.registry.build_controllers` builds any controller on and whose
``plant(variant, **options)`` gives the plant. :class:`ExampleSetup` is that class.
"""

from __future__ import annotations

from fvsafc.examples.registry import Example, example_spec

__all__ = ["ExampleSetup", "example_setup"]

#: An example's references (41) / ``sin(t)/10``, basis (42) / (45), gains and plant.
ExampleSetup = Example


def example_setup(example: str | Example) -> Example:
    """The setup of ``example``: references, basis (42) / (45), the paper's gains and plant.

    Parameters
    ----------
    example : str or Example
        A key of :data:`fvsafc.examples.registry.EXAMPLES`, or an :class:`Example` (a plant of
        one's own, such as one built from an experiment file), used as is.

    Returns
    -------
    Example
        The registry entry, or ``example`` itself.
    """
    return example if isinstance(example, Example) else example_spec(example)
