# hetuav-server replicas. Each pod solves on two solver workers (two concurrent S2DC solves on
# its two cores) and answers 503 + Retry-After when its queue is full; the Service spreads
# requests and clients retry elsewhere.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: hetuav
  labels: {app.kubernetes.io/name: hetuav}
spec:
  replicas: 2
  selector:
    matchLabels: {app.kubernetes.io/name: hetuav}
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxSurge: 1, maxUnavailable: 0}
  template:
    metadata:
      labels: {app.kubernetes.io/name: hetuav}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9090"
        prometheus.io/path: /metrics
    spec:
      # SIGTERM fails /readyz at once; the drain grace gives the endpoints controller time to
      # take the pod out of the Service before in-flight requests are drained.
      terminationGracePeriodSeconds: 45
      securityContext:
        runAsNonRoot: true
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: hetuav
          image: localhost/hetuav:latest
          imagePullPolicy: IfNotPresent
          ports:
            - {name: http, containerPort: 8080}
            # Probes and scraping on a pool of their own: a data port full of slow clients
            # does not fail the liveness probe (and restart the pod).
            - {name: admin, containerPort: 9090}
          env:
            - {name: HETUAV_HOST, value: 0.0.0.0}
            - {name: HETUAV_PORT, value: "8080"}
            - {name: HETUAV_ADMIN_HOST, value: 0.0.0.0}
            - {name: HETUAV_ADMIN_PORT, value: "9090"}
            - {name: HETUAV_SOLVER_WORKERS, value: "2"}
            - {name: HETUAV_SOLVER_QUEUE, value: "4"}
            - {name: HETUAV_MAX_CONNECTIONS, value: "1024"}
            - {name: HETUAV_HEADER_TIMEOUT_S, value: "5"}
            # Bearer API keys from a Secret (one key or sha256:<hex> per line; SIGHUP, or a
            # rollout, reloads them). Uncomment with the keys volume below.
            # - {name: HETUAV_API_KEYS_FILE, value: /etc/hetuav/keys/api-keys}
            - {name: HETUAV_MAX_DEADLINE_MS, value: "10000"}
            - {name: HETUAV_DRAIN_GRACE_MS, value: "5000"}
            - {name: HETUAV_DRAIN_TIMEOUT_S, value: "30"}
            - {name: OPENBLAS_NUM_THREADS, value: "1"}
          resources:
            requests: {cpu: "1", memory: 256Mi}
            limits: {cpu: "2", memory: 1Gi}
          startupProbe:
            httpGet: {path: /livez, port: admin}
            periodSeconds: 1
            failureThreshold: 30
          livenessProbe:
            httpGet: {path: /livez, port: admin}
            periodSeconds: 10
            timeoutSeconds: 2
            failureThreshold: 3
          readinessProbe:
            httpGet: {path: /readyz, port: admin}
            periodSeconds: 2
            timeoutSeconds: 2
            failureThreshold: 1
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: policies, mountPath: /opt/hetuav/share/policies, readOnly: true}
            # - {name: keys, mountPath: /etc/hetuav/keys, readOnly: true}
      volumes:
        # Ship trained policies in a ConfigMap/volume; send SIGHUP (or roll the Deployment)
        # to reload. Replace with the image's built-in directory by removing this volume.
        - name: policies
          emptyDir: {}
        # - name: keys
        #   secret: {secretName: hetuav-api-keys}
      # TLS: terminate it at the ingress, or mount a certificate Secret and set HETUAV_TLS_CERT
      # and HETUAV_TLS_KEY (the probes stay on the plain admin port).
