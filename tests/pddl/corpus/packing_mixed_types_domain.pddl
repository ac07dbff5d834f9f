; Regression for the writer: names of type object next to typed names, in every kind of typed list.
(define (domain packing)
  (:requirements :strips :typing :existential-preconditions :universal-preconditions :derived-predicates)
  (:types box crate - object)
  (:constants spare - object lid - box)
  (:predicates (fits ?o - object ?b - box) (packed ?b - box) (loose ?o - object) (ready ?o - object ?b - box))
  (:derived (ready ?o - object ?b - box) (and (loose ?o) (fits ?o ?b)))
  (:action pack
    :parameters (?o - object ?b - box)
    :precondition (and (ready ?o ?b) (forall (?x - object ?c - crate) (not (fits ?x ?c))))
    :effect (and (packed ?b) (not (loose ?o)))))
