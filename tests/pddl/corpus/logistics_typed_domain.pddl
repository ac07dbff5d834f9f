; Typed logistics: a type hierarchy, typed constants, typed quantifiers, a derived predicate with a typed head.
(define (domain logistics-typed)
  (:requirements :strips :typing :equality :universal-preconditions :existential-preconditions :derived-predicates)
  (:types truck package - locatable
          locatable place - object
          city-place depot - place)
  (:constants hub - depot)
  (:predicates (at ?x - locatable ?p - place) (in ?pkg - package ?t - truck) (link ?a ?b - place)
               (fragile ?pkg - package) (delivered ?x - package))
  (:derived (delivered ?x - package) (exists (?p - city-place) (at ?x ?p)))
  (:action drive
    :parameters (?t - truck ?from ?to - place)
    :precondition (and (at ?t ?from) (link ?from ?to) (not (= ?from ?to)))
    :effect (and (at ?t ?to) (not (at ?t ?from))))
  (:action load
    :parameters (?pkg - package ?t - truck ?p - place)
    :precondition (and (at ?t ?p) (at ?pkg ?p))
    :effect (and (in ?pkg ?t) (not (at ?pkg ?p))))
  (:action unload
    :parameters (?pkg - package ?t - truck ?p - place)
    :precondition (and (at ?t ?p) (in ?pkg ?t))
    :effect (and (at ?pkg ?p) (not (in ?pkg ?t))))
  (:action hub-sort
    :parameters (?t - truck)
    :precondition (and (at ?t hub) (forall (?pkg - package) (not (in ?pkg ?t))))
    :effect (and)))
