# Precoding is CPU-bound on the solver workers of each pod: scale on CPU. (With a Prometheus
# adapter, hetuav_solves_queued per pod is the better signal.)
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: hetuav
spec:
  scaleTargetRef: {apiVersion: apps/v1, kind: Deployment, name: hetuav}
  minReplicas: 2
  maxReplicas: 16
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 70}
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
