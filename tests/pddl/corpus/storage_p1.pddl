; Written for llmtamp's corpus in the style of the IPC-2006 storage instances: two crates, one hoist, one depot.
(define (problem storage-p1)
  (:domain Storage-Propositional)
  (:objects
    depot0-1-1 depot0-1-2 container-0-0 container-0-1 - storearea
    hoist0 - hoist
    crate0 crate1 - crate
    container0 - container
    depot0 - depot
    loadarea - transitarea)
  (:init
    (connected depot0-1-1 depot0-1-2) (connected depot0-1-2 depot0-1-1)
    (in depot0-1-1 depot0) (in depot0-1-2 depot0)
    (on crate0 container-0-0) (on crate1 container-0-1)
    (in crate0 container0) (in crate1 container0)
    (in container-0-0 container0) (in container-0-1 container0)
    (connected loadarea container-0-0) (connected container-0-0 loadarea)
    (connected loadarea container-0-1) (connected container-0-1 loadarea)
    (connected depot0-1-2 loadarea) (connected loadarea depot0-1-2)
    (clear depot0-1-1) (clear depot0-1-2)
    (at hoist0 depot0-1-1) (available hoist0))
  (:goal (and (in crate0 depot0) (in crate1 depot0))))
