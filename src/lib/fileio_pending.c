/* The registry of temporary output files not yet renamed into place, readable from a
 * signal handler. The library installs no handler: the program does, and calls
 * sc_output_remove_pending() from it, so SIGINT or SIGTERM during a long write leaves
 * no OUT.tmpXXXXXX behind.
 *
 * Each slot's state moves FREE -> FILLING -> READY (registered) -> FILLING -> FREE
 * (released) under compare-and-swap, and the handler claims READY slots as CLAIMED: a
 * handler never reads a name being written or freed, even when it runs on another
 * thread, and a thread releasing a claimed slot leaves it (and its name) to the dying
 * process. The atomics are lock-free ints, which is what makes them usable in a handler. */
#include <spincam/fileio.h>

#include <stdatomic.h>
#include <stddef.h>
#include <unistd.h>

/* Only lock-free atomics may be touched by a signal handler. */
_Static_assert(ATOMIC_INT_LOCK_FREE == 2, "the pending-output registry needs lock-free atomic ints");

enum { SLOT_FREE, SLOT_FILLING, SLOT_READY, SLOT_CLAIMED };

#define PENDING_SLOTS 1024

static struct {
    atomic_int state;
    const char *path; /* the caller's string: it stays valid until released */
} slots[PENDING_SLOTS];

int sc_output_pending_add(const char *path)
{
    for (int i = 0; i < PENDING_SLOTS; i++) {
        int expected = SLOT_FREE;
        if (atomic_compare_exchange_strong(&slots[i].state, &expected, SLOT_FILLING)) {
            slots[i].path = path;
            atomic_store(&slots[i].state, SLOT_READY);
            return i;
        }
    }
    return -1;
}

int sc_output_pending_forget(int slot)
{
    if (slot < 0 || slot >= PENDING_SLOTS)
        return 1;
    int expected = SLOT_READY;
    if (!atomic_compare_exchange_strong(&slots[slot].state, &expected, SLOT_FILLING))
        return 0;
    slots[slot].path = NULL;
    atomic_store(&slots[slot].state, SLOT_FREE);
    return 1;
}

void sc_output_remove_pending(void)
{
    for (int i = 0; i < PENDING_SLOTS; i++) {
        int expected = SLOT_READY;
        if (atomic_compare_exchange_strong(&slots[i].state, &expected, SLOT_CLAIMED))
            unlink(slots[i].path);
    }
}
