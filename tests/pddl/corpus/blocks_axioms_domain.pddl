; Blocksworld where "clear" and "above" are derived.
(define (domain blocks-derived)
  (:requirements :strips :negative-preconditions :equality :derived-predicates :existential-preconditions)
  (:predicates (on ?x ?y) (ontable ?x) (holding ?x) (handempty) (clear ?x) (above ?x ?y) (block ?x))
  (:derived (clear ?x) (and (block ?x) (not (holding ?x)) (not (exists (?y) (on ?y ?x)))))
  (:derived (above ?x ?y) (or (on ?x ?y) (exists (?z) (and (on ?x ?z) (above ?z ?y)))))
  (:action pickup
    :parameters (?x)
    :precondition (and (clear ?x) (ontable ?x) (handempty))
    :effect (and (holding ?x) (not (ontable ?x)) (not (handempty))))
  (:action putdown
    :parameters (?x)
    :precondition (holding ?x)
    :effect (and (ontable ?x) (handempty) (not (holding ?x))))
  (:action stack
    :parameters (?x ?y)
    :precondition (and (holding ?x) (clear ?y) (not (= ?x ?y)))
    :effect (and (on ?x ?y) (handempty) (not (holding ?x))))
  (:action unstack
    :parameters (?x ?y)
    :precondition (and (on ?x ?y) (clear ?x) (handempty))
    :effect (and (holding ?x) (not (on ?x ?y)) (not (handempty)))))
