; Rovers streams (DOMAINS.md). test-cfree-ray-conf is only used negated, inside the Blocked axiom.
(define (stream rovers)
  (:stream obj-inv-visible
    :inputs (?v ?o)
    :domain (and (Rover ?v) (Objective ?o))
    :outputs (?q ?y)
    :certified (and (Conf ?v ?q) (Ray ?y) (ImageVisible ?v ?q ?y ?o)))

  (:stream com-inv-visible
    :inputs (?v ?l)
    :domain (and (Rover ?v) (Lander ?l))
    :outputs (?q ?y)
    :certified (and (Conf ?v ?q) (Ray ?y) (ComVisible ?v ?q ?y ?l)))

  (:stream sample-above
    :inputs (?v ?r)
    :domain (and (Rover ?v) (Rock ?r))
    :outputs (?q)
    :certified (and (Conf ?v ?q) (Above ?v ?q ?r)))

  (:stream sample-motion
    :inputs (?v ?q1 ?q2)
    :domain (and (Conf ?v ?q1) (Conf ?v ?q2))
    :outputs (?t)
    :certified (Motion ?v ?q1 ?t ?q2))

  (:stream test-cfree-ray-conf
    :inputs (?y ?v ?q)
    :domain (and (Ray ?y) (Conf ?v ?q))
    :certified (CFreeRayConf ?y ?v ?q)))
