"""Which learners an iteration waits for (docs/architecture.md, "Several learners").

Iteration 1 of a run (and the first after a coordinator restart) waits for any ``learners`` answers; every
later iteration for the learners that answered the one before (the *members*), plus those that *joined*:
a learner that is not a member and answers is counted from the next iteration. A member that stops
answering is dropped when the iteration completes without it (after the timeout of
:class:`~.answers.AnswerLedger`).
"""

from __future__ import annotations

from collections.abc import Collection


class Membership:
    def __init__(self) -> None:
        self.members: set[str] = set()  # the learners the current iteration waits for (empty: any `learners`)
        self.joined: set[str] = set()  # learners that answered the current iteration as non-members

    def admits(self, name: str) -> bool:
        """Whether ``name``'s answer counts for the current iteration; a non-member joins (from the next one)."""
        if not self.members or name in self.members:
            return True
        self.joined.add(name)
        return False

    def missing(self, answered: Collection[str]) -> set[str]:
        """The members that have not answered."""
        return self.members - set(answered)

    def enough(self, answered: Collection[str], learners: int) -> bool:
        """Every member answered (no members yet: at least ``learners`` answers)."""
        return not self.missing(answered) if self.members else len(answered) >= int(learners)

    def advance(self, answered: Collection[str]) -> None:
        """The iteration is counted: the next one waits for those that answered it and those that joined."""
        self.members = set(answered) | self.joined
        self.joined = set()
