"""``memo.last_call``: the last call's result for the same first object and equal other arguments, else a new call."""

from social_foraging.memo import last_call


def test_the_same_object_and_equal_arguments_are_answered_from_the_last_call_and_anything_else_runs():
    calls = []

    @last_call
    def size(items, extra):
        calls.append((items, extra))
        return len(items) + extra

    first, equal_copy = [1, 2], [1, 2]
    assert size(first, 1) == 3 and size(first, 1) == 3
    assert len(calls) == 1                            # the same list and an equal int: not run again
    assert size(equal_copy, 1) == 3 and len(calls) == 2   # an equal but other object runs
    assert size(equal_copy, 2) == 4 and len(calls) == 3   # another second argument runs
    assert size(first, 1) == 3 and len(calls) == 4        # only the last call is remembered
    assert size.__name__ == "size"
