"""The one scheduler of ftc_ray: chunks of episodes over Ray actors, a lost actor's chunk sent again.

A chunk whose actor dies (its node lost) goes back on the list for a live actor, and when no actor is left
one is started where the cluster has room, so a killed node loses no episode.
"""

from __future__ import annotations

from collections.abc import Callable

import ray

# What a lost actor or node looks like to the driver.
LOST = (ray.exceptions.RayActorError, ray.exceptions.ActorDiedError, ray.exceptions.NodeDiedError,
        ray.exceptions.WorkerCrashedError)


def run_chunks(make_actor: Callable[[], object], submit: Callable[[object, tuple], object], chunks: list[tuple],
               workers: int, on_done: Callable[[tuple, object, int, int], None]) -> int:
    """Runs every chunk on `workers` actors from `make_actor()`: `submit(actor, chunk)` returns the Ray object
    ref of its result, and `on_done(chunk, result, live_actors, retried)` gets each result as it arrives
    (in completion order). Returns how many chunks were sent again; the actors are killed at the end."""
    actors = [make_actor() for _ in range(workers)]
    idle = list(actors)
    todo = list(reversed(chunks))
    running: dict = {}
    retried = 0
    try:
        while todo or running:
            while todo and idle:
                actor = idle.pop()
                chunk = todo.pop()
                running[submit(actor, chunk)] = (actor, chunk)
            ready, _ = ray.wait(list(running), num_returns=1)
            actor, chunk = running.pop(ready[0])
            try:
                result = ray.get(ready[0])
            except LOST:
                retried += 1
                todo.append(chunk)  # its episodes again, on another actor
                actors.remove(actor)
                if not actors:
                    # Every actor gone: start one where the cluster has room now.
                    actors.append(make_actor())
                    idle.append(actors[-1])
                continue
            idle.append(actor)
            on_done(chunk, result, len(actors), retried)
    finally:
        for a in actors:
            ray.kill(a)
    return retried
