; Briefcase world: moving the briefcase moves everything in it (forall/when); quantified, disjunctive and
; implicative conditions.
(define (domain briefcase-adl)
  (:requirements :adl :equality)
  (:predicates (at-b ?l) (at ?o ?l) (in ?o) (item ?o) (place ?l) (road ?a ?b) (locked ?l) (key ?o)
               (heavy ?o))
  (:action move
    :parameters (?from ?to)
    :precondition (and (at-b ?from) (place ?to) (not (= ?from ?to))
                       (or (road ?from ?to) (road ?to ?from))
                       (imply (locked ?to) (exists (?k) (and (key ?k) (in ?k)))))
    :effect (and (at-b ?to) (not (at-b ?from))
                 (forall (?o) (when (in ?o) (and (at ?o ?to) (not (at ?o ?from)))))))
  (:action put-in
    :parameters (?o ?l)
    :precondition (and (item ?o) (at ?o ?l) (at-b ?l) (not (in ?o))
                       (imply (heavy ?o) (forall (?p) (not (and (in ?p) (heavy ?p))))))
    :effect (in ?o))
  (:action take-out
    :parameters (?o)
    :precondition (in ?o)
    :effect (not (in ?o))))
