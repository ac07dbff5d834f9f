; The vault is locked and no key exists, so the gold can never be fetched.
(define (problem briefcase-unsolvable)
  (:domain briefcase-adl)
  (:objects home vault gold)
  (:init (place home) (place vault) (at-b home) (item gold) (at gold vault) (road home vault) (locked vault))
  (:goal (at gold home)))
